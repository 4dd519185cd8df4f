// nimbus/bake/capture_pass.h — stage: one capture pass of progressive radiosity over every
// probe (Nijasure 2004; Greger's irradiance volume), and the state it carries between passes.
//
// Pass 0 captures what each probe sees directly (emission, the environment), tests it for
// geometry (relocate.h), records its leak statistics, the closed-form SH of the delta lights
// and the sampled SH of the area lights it sees (cubemap::areaLightsSH, kAreaLightSamples²
// each: the capture's own light texels alias and are dropped). Each later pass captures again
// with every surface shading to
//     Le + albedo/π · (E_lights(x, n) + E_probes(x, n))
// (bounceRadiance) where E_probes gathers the previous pass's probes without their delta
// lights and the area lights they saw directly, dilated, a little above the surface
// (kGatherNormalBias), and corrected for what stands next to the hit (Note [Near-field
// gather]); no light is counted twice. When it fits in memory, the first bounce pass records
// its hits and every bounce pass replays them with no ray cast (HitReplay). Passes stop when
// every probe has converged (kResidualFloor, remainingChange).
//
// Determinism: every probe writes its own slots; reductions run in probe order, so the result
// does not depend on the thread count. A pass takes the list of probes it captures, so a
// distributed bake can split them across processes.
//
// Thread-safety: a CaptureContext is read-only once built; capturePass writes `field` and
// `state` from the caller's task arena.
#pragma once

#include <nimbus/bake/distribution.h>
#include <nimbus/bake/options.h>
#include <nimbus/bake/sample.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/lattice/probe_field.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/sh/cubemap.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <span>
#include <vector>

namespace nimbus::bake {

/// What every capture stage of one bake shares.
class CaptureContext {
public:
    /// `resolved` and `tracer` must outlive the context; `field` gives the probes to capture.
    CaptureContext(const scene::RayTracer& tracer, const BakeOptions& resolved, const lattice::ProbeField& field,
                   Progress progress = {});

    const scene::RayTracer& tracer;
    const BakeOptions& options;
    /// Data slots that are real lattice points, in slot order.
    std::vector<std::size_t> probes;
    /// The cube-map projection of the bake's order and face resolution.
    sh::CubeProjection table;
    /// Per texel of a capture (the same for every probe): its distance bin and solid angle.
    std::vector<int> texelBin;
    std::vector<double> texelSolidAngle;
    /// The scene's environment over each texel of a capture (Note [Prefiltered environment] in
    /// nimbus/cubemap/capture.h); null when a point sample is as good.
    std::shared_ptr<const sh::CubeMapImage> environment;
    /// The finished later stages kept for a resume (BakeOptions::checkpoint); null: none.
    StageStore* stages = nullptr;

    /// The capture options of probe slot `probe` (seeded by it); `normals` records hit normals.
    cubemap::CaptureOptions captureOptions(std::size_t probe, bool normals) const;
    /// Runs `work(slot)` over `probes` in parallel chunks, reporting progress between chunks.
    void forEachProbe(int pass, double residual, const std::function<void(std::size_t)>& work) const;

private:
    Progress mProgress;
};

/// What one probe's bounce captures repeat from pass to pass, recorded by the first bounce
/// pass (Note [Hit replay] in capture_pass.cpp). The probe, its rays and so its hits are the
/// same in every pass, and so is everything about a hit but the probes it gathers from: a
/// later pass is this record applied to the new gather SH, with no ray cast.
struct HitReplay {
    /// Per texel (planar RGB, 6R² each): the capture without the gather, as the texel's mean
    /// (environment, lights seen, emission, and albedo/π times the lights at each hit).
    std::vector<float> baseRed, baseGreen, baseBlue;
    std::vector<glm::dvec3> lights;  ///< the SH of the area-light texels (n² RGB), subtracted as every pass does
    /// Per surface hit, in capture order: its texel, albedo/π times its stratum's weight (cubemap::stratumWeights), the
    /// 8 gather probes (slot) and weights (0 for unused corners), and the clamped cosine's SH
    /// at its shading normal (Â_k·Y_k(n), n² each).
    std::vector<std::uint32_t> texel;
    std::vector<float> albedo;
    std::vector<std::uint32_t> corner;
    std::vector<float> weight;
    std::vector<float> cosine;
    bool recorded() const { return !baseRed.empty(); }
};

/// What a bounce pass computes at a surface hit that is the same in every pass: the lights'
/// irradiance (next-event estimation, seeded by the hit) and its gather's near-field factor.
struct HitConstants {
    glm::dvec3 lights{0.0};
    glm::dvec3 nearField{1.0};
};

/// Per-probe radiance of the radiosity passes, indexed by data slot (n² RGB each).
struct RadiosityState {
    /// The lights seen directly (pass 0): the delta lights' closed-form SH and the area
    /// lights' sampled SH; never gathered.
    std::vector<glm::dvec3> delta;
    std::vector<glm::dvec3> current;    ///< this pass's capture without the area lights' texels
    std::vector<glm::dvec3> previous;   ///< the previous pass's `current`
    /// The previous pass's `current` as a field (float, no gradients, dilated): what surfaces
    /// gather from in the next pass.
    lattice::ProbeField gather;
    std::vector<std::uint64_t> rays; ///< rays of the last pass, per slot
    std::vector<std::uint64_t> firstRays; ///< pass 0's rays, per slot: the measured cost of a probe
    /// With cacheLights, each surface hit's HitConstants, per probe in the order its bounce
    /// capture shades them, filled by the first bounce pass and read by the later ones.
    bool cacheLights = false;
    std::vector<std::vector<HitConstants>> lightCache;
    /// With replayHits (which supersedes cacheLights), every probe's HitReplay, filled by the
    /// first bounce pass: the later passes cast no rays.
    bool replayHits = false;
    std::vector<HitReplay> replay;
    /// With a distribution (BakeOptions::distribution), each probe's rank (by index into
    /// CaptureContext::probes): equal shares in pass 0, then by pass 0's rays, fixed from pass
    /// 1 on, so that each probe's hit replay or light cache stays on the rank that made it.
    std::vector<int> owner;
    std::vector<StageShare> shares; ///< each distributed pass's (BakeReport::shares)

    /// Zeroed state for the allocated `field`.
    explicit RadiosityState(const lattice::ProbeField& field);
};

/// Each probe's rank (by index into CaptureContext::probes) for the passes after the first,
/// over `ranks`: runs of about equal pass-0 rays (RadiosityState::firstRays).
std::vector<int> sharedByFirstPass(const CaptureContext& ctx, const RadiosityState& state, int ranks);

/// Rebuilds `state.gather` from `field` and `state.current`, as a pass leaves it: how a bake
/// resumed from a checkpoint (nimbus/bake/checkpoint.h) gets the gather back.
void rebuildGather(const CaptureContext& ctx, const lattice::ProbeField& field, RadiosityState& state);

/// The convergence measure (PassReport::residual) relates each probe's change to its own
/// irradiance, but no less than this fraction of the probes' mean: a probe in a dark corner
/// does not hold the bake (the error estimate floors its relative error the same way).
inline constexpr double kResidualFloor = 0.1;
/// One probe's part of that measure, from its SH `now` and `before` (n² RGB each): the norms
/// of the change and of `now` over the irradiance along ±X, ±Y, ±Z (18 values).
struct ProbeChange {
    double change = 0.0, size = 0.0;
};
ProbeChange probeChange(int order, std::span<const glm::dvec3> now, std::span<const glm::dvec3> before);
/// The measure over probes: the RMS of change / max(size, kResidualFloor × the mean size).
double relativeChangeRms(const std::vector<ProbeChange>& probes);

/// The change the passes after one with residual `residual` would still make, if it keeps
/// falling by the ratio q to the `previous` pass's (a geometric series: r·q/(1 − q)); infinite
/// while it does not fall. The bake stops when both this and the residual are below the
/// tolerance: the interior of a house of albedo 0.7 falls by only q ≈ 0.62 a pass, so a
/// residual of 1% there leaves 1.6% to come.
inline double remainingChange(double residual, double previous) {
    const double q = previous > 0.0 ? residual / previous : 1.0;
    return q < 1.0 ? residual * q / (1.0 - q) : std::numeric_limits<double>::infinity();
}

/// Where probe slot `i` is captured: its lattice point plus its relocation offset.
glm::dvec3 probePosition(const lattice::ProbeField& field, std::size_t i);

/// How far above a surface hit its gather samples the probes [spacings, along the shading
/// normal]. On the surface itself a probe just behind a thin wall sees the wall at about the
/// hit's distance, so its visibility weight stays near 1 and the next room's light leaks into
/// the bounce; lifted by a quarter spacing (DDGI's normal bias, Majercik et al. 2019) the
/// point is farther than that probe's hit distances and Chebyshev's bound drops it. Measured on
/// the bundled level at 96 error points (0.75 m): leak-aware mean error 51% → 28%, under the
/// lamps 48% → 10%; the other bundled scenes change by under 1.1 points (docs/benchmarks.md).
inline constexpr double kGatherNormalBias = 0.25;

/// Samples per axis of each area light a probe sees (cubemap::areaLightsSH): 16² shadow rays
/// a light, a sixth of a 6×16² capture's rays. Under the Cornell box's light its direct light
/// is within 0.6% of a 6×256² capture on average, where the capture's own texels are 18.6%
/// off at R = 16 and 4.3% at R = 64 (test AreaLights.UnderTheCornellLight…).
inline constexpr int kAreaLightSamples = 16;

/// The directly seen area lights' SH at probe `key`'s position `pos` (seeded by the key).
sh::RadianceSH probeAreaLights(const CaptureContext& ctx, const glm::dvec3& pos, std::uint64_t key);

/// Note [Unseen gather]
/// A hit gathers at a point lifted off it along its normal (kGatherNormalBias), and the
/// leak-aware weights renormalise over whatever corners the point has. Both fail in a space
/// smaller than the gather's cells: inside a closed box under the level's stair (0.56 × 0.33
/// × 0.53 m, every wall's hit a quarter of a 1.5 m spacing from the wall) the lift put the
/// floor's gather point above the box's lid, in the lit room, and the box's walls gathered
/// that room's light; from the level-2 probes inside, a point there read 44 W/m² where the
/// reference reads 0.05. So the lift stops at kGatherFreeFraction of the way to the surface
/// the normal meets, and where the corners' visibility terms (SampleCorners::seen) say no
/// corner is likely to see the gather point (below kGatherUnseen), rays from it to each
/// corner's capture point decide: if none arrives, the field holds nothing of the light
/// there and the hit gathers none of it (its near-field and own lights remain). Only a space
/// no probe of the gather sees is affected; the rays are cast for the few hits whose
/// corners' bound is that low.
inline constexpr double kGatherFreeFraction = 0.5;
/// Below this SampleCorners::seen the gather tests its corners with rays.
inline constexpr double kGatherUnseen = 0.05;

/// Where a surface hit gathers and from which probes (Note [Unseen gather]): no corners
/// when none sees the gather point.
struct GatherCorners {
    glm::dvec3 position{0.0};
    SampleCorners corners;
};
GatherCorners gatherCorners(const scene::RayTracer& tracer, const lattice::ProbeField& gather, const scene::Hit& h);

/// The probes' irradiance a surface hit gathers in a bounce pass (leak-aware, without
/// gradients, at gatherCorners()), before its near-field factor.
glm::dvec3 gatherIrradiance(const scene::RayTracer& tracer, const lattice::ProbeField& gather, const scene::Hit& h);

/// Note [Near-field gather]
/// The gather interpolates probes up to a spacing away. Their captures see past what stands
/// next to the hit — the other wall of a corner, a window's reveal, the stair above a step —
/// so a hit in a concave place gathers the light of the room where its own hemisphere meets
/// a nearby surface. In those directions it sees that surface instead, whose exitant radiance
/// is taken as the hit's own, L = Le + ρ/π (E_lights + E_gather) (the neighbours of a hit are
/// mostly of its material and lit alike). With a the cosine-weighted fraction of the hit's
/// hemisphere that meets a surface within kNearFieldRange gather spacings, the hit's
/// irradiance is E_lights + (1 − a) E_gather + a π L, that is
///     E_lights (1 + a ρ) + a π Le + E_gather (1 − a (1 − ρ))     (per channel)
/// which leaves a uniform field (a furnace) unchanged. a comes from kNearFieldRays stratified
/// cosine-distributed occlusion rays seeded by the hit, so it is the same in every pass
/// (HitConstants). Without it the gather adds light at every bounce. The probes' indirect
/// light (summed over the six axis normals of every valid probe, against the reference),
/// converged, without → with: the level's house 1.07–1.10 → 1.03, two_rooms 1.045 → 1.017,
/// the Cornell box 1.012 → 1.014, the courtyard 0.985 → 0.975 (docs/bake.md "Near-field
/// gather").
inline constexpr int kNearFieldRaysPerAxis = 2;
inline constexpr int kNearFieldRays = kNearFieldRaysPerAxis * kNearFieldRaysPerAxis;
/// How far a near-field ray looks [gather spacings]: what the probes interpolated across one
/// cell cannot resolve. Measured 0.5 and 1: at 0.5 the level's house stays 3–4% high.
inline constexpr double kNearFieldRange = 1.0;
/// The cosine-weighted fraction a above for hit `h` of a gather field of spacing `spacing` [m].
double nearFieldOcclusion(const scene::RayTracer& tracer, const scene::Hit& h, double spacing, std::uint64_t seed);

/// Exitant radiance of a surface in passes ≥ 1 (the file comment): lights by next-event
/// estimation at the hit, seeded by the hit position so that the result does not depend on
/// which thread shades it; everything else from `gather`, which must outlive the callback.
cubemap::SurfaceRadiance bounceRadiance(const scene::RayTracer& tracer, const lattice::ProbeField& gather, std::uint64_t seed);

/// The most memory RadiosityState::replay takes for `probes` probes (every ray a hit).
std::uint64_t hitReplayBytes(std::size_t probes, const BakeOptions& resolved);
/// Without a memory budget (BakeOptions::maxMemory = 0), the hit replay is kept up to this
/// size, else the bake falls back to the light cache: a default a lighting artist's machine
/// holds beside the bake (the Cornell box's default bake needs about 0.3 GiB).
inline constexpr std::uint64_t kDefaultHitReplayBytes = std::uint64_t(2) << 30;
/// The most memory RadiosityState::lightCache takes for `probes` probes (every ray a hit).
std::uint64_t lightCacheBytes(std::size_t probes, const BakeOptions& resolved);

/// Pass `pass` over ctx.probes: captures (pass 0 also relocates, records leak statistics and
/// delta lights into `field` and `state`), the residual against the previous pass, and the
/// gather field for the next. `residual` is the previous pass's, for progress only.
PassReport capturePass(const CaptureContext& ctx, int pass, double residual, lattice::ProbeField& field, RadiosityState& state);

/// One probe of a finer level (nimbus/bake/refine.h), captured as a further pass would: the
/// surfaces lit by the lights and by `gather` (the last pass's probes, as RadiosityState::gather).
struct ProbeCapture {
    std::uint8_t flags = 0;             ///< kProbeValid, kProbeRelocated
    glm::dvec3 position{0.0};           ///< where it was captured [m]
    std::vector<glm::dvec3> sh;         ///< the full radiance SH with the delta lights (n² RGB)
    std::vector<float> distances;       ///< leak statistics (kDistanceBins × 2)
    std::vector<float> visibility;      ///< each runtime light's
    std::vector<float> edgeDistance;    ///< each runtime light's shadow-edge distance (with ProbeField::hasEdgeDistances)
    std::vector<glm::dvec3> sky;        ///< with a sky layer: the environment's direct light (n² RGB), part of `sh`
    std::uint64_t rays = 0;
};
/// Captures at lattice point `pos`, relocating within `spacing` (the level's) like pass 0,
/// seeded by `key` (unique per probe of the bake).
ProbeCapture captureProbe(const CaptureContext& ctx, const lattice::ProbeField& gather, const glm::dvec3& pos, double spacing, std::uint64_t key);

/// `count` captures, captured[j] = capture(j) (thread-safe, a function of j alone), shared
/// among BakeOptions::distribution's ranks by count (their cost is not known before they are
/// cast) and exchanged, so that every rank holds all of them (nimbus/bake/distribution.h).
StageShare shareCaptures(const CaptureContext& ctx, const std::string& stage, std::size_t count,
                         const std::function<ProbeCapture(std::size_t)>& capture, std::vector<ProbeCapture>& captured);

/// The output SH of every valid probe: the last pass's full capture plus the delta lights.
void composeProbes(const CaptureContext& ctx, const RadiosityState& state, lattice::ProbeField& field);

} // namespace nimbus::bake
