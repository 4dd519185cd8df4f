// nimbus/bake/sample.h — the bake's own reference-quality sampler of a probe field (double
// precision; the runtime library, nimbus/runtime/probe_volume.h, has the fast one). The bake
// gathers through it in every radiosity pass, and the error estimate measures through it.
//
// Thread-safety: pure functions of a const field.
#pragma once

#include <nimbus/lattice/probe_field.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/sh/coeffs.h>

#include <glm/vec3.hpp>

#include <cstddef>
#include <vector>

namespace nimbus::bake {

using lattice::Layer;

struct SampleOptions {
    bool gradients = true;  ///< extrapolate each probe along its gradient
    bool leakAware = false; ///< weight probes by visibility and normal (lattice/leak_weights.h)
    Layer layer = Layer::Total;
    /// Clamp each corner's extrapolation to the cell's range (Note [Bounded gradients]), as
    /// the runtime does; false only for the refinement's indicator (Note [Refinement indicator]).
    bool boundedGradients = true;
};

/// Radiance SH at `positionWS` by trilinear interpolation of the valid probes around it
/// (weights renormalised over the valid ones; positions outside the lattice are clamped), in
/// the finest level refined there (ProbeField::levelAt).
/// `normalWS` (may be zero) is used by the leak-aware weights. With Layer::Total each runtime
/// light adds its direct light as a delta, (E·v) Y_k(ω) with E its unshadowed irradiance, ω
/// the direction to it and v its interpolated visibility.
sh::RadianceSH sampleRadiance(const lattice::ProbeField& field, const glm::dvec3& positionWS, const glm::dvec3& normalWS,
                              const SampleOptions& options);
/// Irradiance E(positionWS, normalWS) [W/m²]: the probes' SH convolved with the clamped
/// cosine, plus (Layer::Total) each runtime light's exact direct irradiance (cosine, 1/r²,
/// spot cone: lattice::directIrradiance) times its visibility, interpolated with the SH's
/// weights without their normal term (SampleCorners::lightWeight). (Evaluating sampleRadiance() instead would blur the runtime lights through the
/// SH order.)
glm::dvec3 sampleIrradiance(const lattice::ProbeField& field, const glm::dvec3& positionWS, const glm::dvec3& normalWS,
                            const SampleOptions& options);
/// The probes a sample at the point interpolates and their weights (normalised; leak-aware
/// and fallback rules applied), in the finest level refined there: what the samplers above
/// weight the probes' SH and visibility with, for callers that repeat one sample over
/// changing SH (the bake's hit replay, nimbus/bake/capture_pass.h). `offset` is each probe's
/// offset from its capture point to the (clamped) point, what gradients extrapolate along.
struct SampleCorners {
    const lattice::ProbeField* field = nullptr; ///< the level sampled
    int count = 0;
    std::size_t index[8];
    double weight[8];
    /// The weights a runtime light's visibility and shadow-edge distance are blended with:
    /// `weight` without the leak-aware normal term (Note [Light weights] in
    /// lattice/leak_weights.h), normalised; equal to `weight` when not leak-aware.
    double lightWeight[8];
    glm::dvec3 offset[8];
    /// Every usable corner of the cell, weighted or not: the range the gradient limiter
    /// clamps each corner's extrapolation to (Note [Bounded gradients] in lattice/probe_field.h).
    int cellCount = 0;
    std::size_t cell[8];
    /// How likely the corners are to see the point: their visibility terms (the leak-aware
    /// Chebyshev bound, lattice/leak_weights.h, unfloored) blended with the trilinear weights;
    /// 1 when not leak-aware. What the bake's gather tests before it trusts the corners
    /// (Note [Unseen gather] in nimbus/bake/capture_pass.h).
    double seen = 1.0;
};
SampleCorners sampleCorners(const lattice::ProbeField& field, const glm::dvec3& positionWS, const glm::dvec3& normalWS,
                            const SampleOptions& options);
/// sampleIrradiance() from corners already found at the point (sampleCorners on `field`, or
/// those corners edited by the caller): the same value, to the bit, for unedited corners.
glm::dvec3 cornerIrradiance(const lattice::ProbeField& field, const SampleCorners& corners, const glm::dvec3& positionWS,
                            const glm::dvec3& normalWS, const SampleOptions& options);
/// The sky layer's SH at the point (the environment's direct light, as baked: ProbeField::sky),
/// with the SH's weights and without gradients; zero for a field without a sky layer.
sh::RadianceSH sampleSky(const lattice::ProbeField& field, const glm::dvec3& positionWS, const glm::dvec3& normalWS,
                         const SampleOptions& options);
/// Each runtime light's visibility at the point (SampleCorners::lightWeight), in the field's order:
/// through the blended shadow-edge distance for point, spot and directional lights of a field
/// that has them (lattice/runtime_light.h, Note [Shadow edges]), else the blended fraction.
std::vector<double> sampleVisibility(const lattice::ProbeField& field, const glm::dvec3& positionWS, const glm::dvec3& normalWS,
                                     const SampleOptions& options);
/// Each runtime light's shadow-edge distance at the point [m], blended with the same weights;
/// zeros for a field without them.
std::vector<double> sampleEdgeDistance(const lattice::ProbeField& field, const glm::dvec3& positionWS, const glm::dvec3& normalWS,
                                       const SampleOptions& options);

/// True when no surface of `tracer` lies on the segment from `positionWS` to the capture point
/// of probe `index` of `level` (a level field: SampleCorners::field), its ends excepted.
bool seesProbe(const scene::RayTracer& tracer, const lattice::ProbeField& level, std::size_t index, const glm::dvec3& positionWS);
/// The trilinear corners at a point (sampleCorners with trilinear options: measured and
/// filled probes, no leak-aware weights) less those that `tracer` finds hidden from it (a
/// surface on the segment from the point to the probe's capture point), the weights
/// renormalised over the rest; all of them when every one is hidden (a point inside a wall).
/// What a finer level's boundary probes are set from (refine.h, Note [Boundary probes]).
SampleCorners seenCorners(const scene::RayTracer& tracer, const lattice::ProbeField& field, const glm::dvec3& positionWS);
/// The values of the probes at `corners` (from sampleCorners or seenCorners on `field`, weights
/// normalised): their SH without gradients, each runtime light's visibility (through the
/// blended shadow-edge distance where the field has them, as sampleVisibility), each one's
/// blended shadow-edge distance (zeros without), and their sky layer (zero without).
struct CornerValues {
    sh::RadianceSH sh, sky;
    std::vector<double> visibility, edgeDistance;
};
CornerValues cornerValues(const lattice::ProbeField& field, const SampleCorners& corners);

} // namespace nimbus::bake
