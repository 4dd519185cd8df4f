// nimbus/bake/bake.h — the level lighting bake: a lattice of SH irradiance probes captured by
// ray-cast cube maps, with progressive radiosity, probe validity, gradients and leak data.
//
// Light transport (docs/bake.md). Pass 0 captures, at every probe, what it sees directly:
// emissive surfaces, area lights, the environment; point, spot and directional lights are
// added in closed form with shadow rays (cubemap::analyticLightsSH). Each later pass
// re-captures with every surface's exitant radiance
//     Le + albedo/π · (E_delta(x, n) + E_probes(x, n)),
// where E_delta is the exact irradiance from the delta lights at the hit point (shadow rays:
// never through the probes) and E_probes is the irradiance of the previous pass's probes
// *without* their delta-light part, trilinearly interpolated at x (Nijasure 2004, Greger's
// irradiance volume). No light is counted twice: delta lights enter a surface only through
// E_delta, everything else only through the probes. Passes stop when the relative change of
// probe irradiance falls below the tolerance, or after the bounce limit.
//
// Validity. A probe whose capture rays meet back faces more often than the threshold (25%) is
// inside geometry: it is moved along its freest direction (a capture offset) and captured
// again; if still inside, it is marked invalid and filled from valid neighbours (dilation).
//
// Parallelism and determinism: probes are independent within a pass and run on TBB; every
// per-probe result lands in its own slot and every reduction runs in probe order, so the same
// inputs and seed give bit-identical output for any thread count. The probe loop takes a
// range, so a distributed bake can later split probes across processes.
//
// Thread-safety: bake() is reentrant; it uses the caller's task arena for threads.
#pragma once

#include <nimbus/lattice/probe_field.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/sh/coeffs.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace nimbus::bake {

enum class GradientKind { None, Lattice, Capture };
enum class Quality { Draft, Default, High };

struct BakeOptions {
    Quality quality = Quality::Default;
    double spacing = 0.0;       ///< [m]; 0 = from quality (longest extent / 6, 12, 24)
    int order = 3;              ///< SH order, 1 to 8
    int cubeRes = 0;            ///< 0 = from quality (8, 16, 32)
    int supersample = 1;
    int bounces = -1;           ///< radiosity passes after pass 0; −1 = from quality (4, 8, 16)
    double tolerance = -1.0;    ///< relative change to stop at; −1 = from quality (0.02, 0.01, 0.005)
    GradientKind gradients = GradientKind::None;
    bool sparse = false;
    double sparseDistance = 0.0; ///< [m]; 0 = 1.5 × spacing
    double backFaceThreshold = 0.25;
    std::uint64_t seed = 1;
    std::uint64_t maxMemory = 0; ///< bytes; 0 = no limit
    int errorPoints = 24;        ///< random points for the error estimate (0 = skip)
    std::uint64_t errorSamples = 2048; ///< reference samples per error point

    /// Fills the quality-derived defaults for a scene with the given bounds.
    BakeOptions resolved(const scene::Bounds& domain) const;
};

struct PassReport {
    int pass = 0;
    double seconds = 0.0;
    std::uint64_t rays = 0;
    double residual = 0.0; ///< relative change of probe irradiance against the previous pass (1 for pass 0)
};

struct BakeReport {
    std::size_t latticeProbes = 0;   ///< dims.x · dims.y · dims.z
    std::size_t probes = 0;          ///< allocated and in the lattice
    std::size_t skippedProbes = 0;   ///< not allocated (sparse)
    std::size_t invalidProbes = 0;
    std::size_t relocatedProbes = 0;
    std::size_t filledProbes = 0;
    std::uint64_t memoryEstimate = 0; ///< bytes, before the bake
    std::uint64_t memorySaved = 0;    ///< bytes the sparse lattice did not allocate
    std::uint64_t peakMemory = 0;     ///< bytes (process peak resident set)
    std::vector<PassReport> passes;
    bool converged = false;
    std::uint64_t rays = 0;
    double seconds = 0.0;
    // Error estimate: irradiance at random points between probes against the reference.
    std::size_t errorPoints = 0;
    double meanRelativeError = 0.0;
    double p95RelativeError = 0.0;
    double referenceStandardError = 0.0; ///< mean relative standard error of the reference itself
    double meanRelativeErrorLeakAware = 0.0; ///< the same with leak-aware sampling
    double p95RelativeErrorLeakAware = 0.0;
    BakeOptions options;                 ///< as resolved
};

/// Called from the bake's main thread: pass, probes done, probes in the pass, last residual.
using Progress = std::function<void(int pass, std::size_t done, std::size_t total, double residual)>;

/// Bytes the bake will need for a lattice of `probes` probes: probe data, per-thread capture
/// buffers and the BVH. Checked against maxMemory before anything is allocated.
std::uint64_t estimateMemory(std::size_t probes, const BakeOptions& resolved, std::size_t triangles, int threads);

lattice::ProbeField bake(const scene::RayTracer& tracer, const BakeOptions& options, BakeReport& report,
                         const Progress& progress = {});

// ---- Sampling (the bake's own reference-quality sampler; the runtime library has the fast one)

struct SampleOptions {
    bool gradients = true; ///< extrapolate each probe along its gradient
    bool leakAware = false; ///< weight probes by visibility (distance statistics) and normal
};

/// Radiance SH at `positionWS` by trilinear interpolation of the valid probes around it
/// (weights renormalised over the valid ones; positions outside the lattice are clamped).
/// `normalWS` (may be zero) is used by the leak-aware weights.
sh::RadianceSH sampleRadiance(const lattice::ProbeField& field, const glm::dvec3& positionWS, const glm::dvec3& normalWS,
                              const SampleOptions& options);
glm::dvec3 sampleIrradiance(const lattice::ProbeField& field, const glm::dvec3& positionWS, const glm::dvec3& normalWS,
                            const SampleOptions& options);

// ---- Error estimates against the reference

/// Random points between the probes (inside the allocated lattice, not in or touching
/// geometry), random normals, and the reference path tracer's irradiance there.
struct ErrorPoints {
    std::vector<glm::dvec3> points, normals, reference, referenceError;
};
ErrorPoints makeErrorPoints(const scene::RayTracer& tracer, const lattice::ProbeField& field, int count, std::uint64_t samples,
                            std::uint64_t seed);

/// Relative irradiance error of `field` sampled at the points, against the reference,
/// floored at 10% of the points' mean irradiance.
struct ErrorEstimate {
    double mean = 0.0, p95 = 0.0, referenceNoise = 0.0;
};
ErrorEstimate estimateError(const lattice::ProbeField& field, const ErrorPoints& points, const SampleOptions& options);

const char* gradientKindName(GradientKind k);
const char* qualityName(Quality q);

} // namespace nimbus::bake
