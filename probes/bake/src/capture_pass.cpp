// Stage: one capture pass of progressive radiosity (nimbus/bake/capture_pass.h).
#include <nimbus/bake/capture_pass.h>

#include <nimbus/bake/dilate.h>
#include <nimbus/bake/light_layers.h>
#include <nimbus/bake/relocate.h>
#include <nimbus/bake/sample.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/limits.h>
#include <nimbus/core/random.h>
#include <nimbus/core/sampling.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <span>

namespace nimbus::bake {

namespace {

// Irradiance at 6 axis normals from an SH (the residual's measure of a probe).
void axisIrradiance(int order, std::span<const glm::dvec3> sh, double out[18]) {
    static const glm::dvec3 axes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    const std::size_t n = std::size_t(order * order);
    thread_local std::vector<double> y;
    y.resize(n);
    for (int a = 0; a < 6; ++a) {
        sh::evalBasis(order, axes[a], y);
        glm::dvec3 e(0.0);
        for (std::size_t i = 0; i < n; ++i) e += sh::clampedCosineCoefficient(sh::bandOf(int(i))) * y[i] * sh[i];
        for (int c = 0; c < 3; ++c) out[3 * a + c] = e[c];
    }
}

// Leak statistics of one capture: the solid-angle weighted mean and mean square of the hit
// distance (clamped to `maxDistance`) in each of the kDistanceBins direction bins.
void leakStatistics(const CaptureContext& ctx, const cubemap::Capture& c, double maxDistance, float* out) {
    double w[lattice::kDistanceBins] = {}, m1[lattice::kDistanceBins] = {}, m2[lattice::kDistanceBins] = {};
    for (std::size_t t = 0; t < c.distance.size(); ++t) {
        const int bin = ctx.texelBin[t];
        const double om = ctx.texelSolidAngle[t];
        const double d = std::min(double(c.distance[t]), maxDistance);
        w[bin] += om;
        m1[bin] += om * d;
        m2[bin] += om * d * d;
    }
    for (int b = 0; b < lattice::kDistanceBins; ++b) {
        out[std::size_t(b) * 2] = float(m1[b] / w[b]);
        out[std::size_t(b) * 2 + 1] = float(m2[b] / w[b]);
    }
}

// The pass's change of the probes' irradiance along the six axes, per probe, in probe order
// (relativeChangeRms). A global ratio (Σ change² over Σ irradiance²) is the outdoor probes'
// change: it stopped the bundled level's bake with the probes inside the house 7–17% short of
// their converged light (docs/bake.md "Convergence").
double passResidual(const CaptureContext& ctx, const lattice::ProbeField& field, const RadiosityState& state) {
    const std::size_t n = std::size_t(field.coefficientCount());
    std::vector<ProbeChange> changes;
    std::vector<glm::dvec3> tot(n), prev(n);
    for (std::size_t i : ctx.probes) {
        if (!(field.flags[i] & lattice::kProbeValid)) continue;
        for (std::size_t k = 0; k < n; ++k) {
            tot[k] = state.current[i * n + k] + state.delta[i * n + k];
            prev[k] = state.previous[i * n + k] + state.delta[i * n + k];
        }
        changes.push_back(probeChange(field.order, tot, prev));
    }
    return relativeChangeRms(changes);
}

// The next pass gathers from this pass's SH without the lights seen directly, dilated so that
// surfaces next to invalid probes still gather light.
void updateGather(const CaptureContext& ctx, int pass, const lattice::ProbeField& field, RadiosityState& state) {
    const std::size_t n = std::size_t(field.coefficientCount());
    lattice::ProbeField& gather = state.gather;
    if (pass == 0) gather.distances = field.distances;
    for (std::size_t i : ctx.probes) {
        gather.flags[i] = field.flags[i];
        for (int a = 0; a < 3; ++a) gather.offsets[3 * i + std::size_t(a)] = field.offsets[3 * i + std::size_t(a)];
        for (std::size_t k = 0; k < n; ++k)
            for (int ch = 0; ch < 3; ++ch) gather.shOf(i)[3 * k + std::size_t(ch)] = float(state.current[i * n + k][ch]);
    }
    dilate(gather, ctx.probes);
}

} // namespace

std::vector<int> sharedByFirstPass(const CaptureContext& ctx, const RadiosityState& state, int ranks) {
    std::vector<double> cost(ctx.probes.size());
    for (std::size_t k = 0; k < cost.size(); ++k) cost[k] = double(state.firstRays[ctx.probes[k]]);
    return shareByCost(cost, ranks);
}

void rebuildGather(const CaptureContext& ctx, const lattice::ProbeField& field, RadiosityState& state) { updateGather(ctx, 0, field, state); }

CaptureContext::CaptureContext(const scene::RayTracer& t, const BakeOptions& resolved, const lattice::ProbeField& field,
                               Progress progress)
    : tracer(t), options(resolved), table(resolved.order, resolved.cubeRes),
      environment(cubemap::prefilterEnvironment(t.scene().environment, resolved.cubeRes * resolved.supersample)), mProgress(std::move(progress)) {
    for (std::size_t i = 0; i < field.probeCapacity(); ++i)
        if (field.inLattice(i)) probes.push_back(i);
    const int res = options.cubeRes;
    for (int f = 0; f < 6; ++f)
        for (int j = 0; j < res; ++j)
            for (int ii = 0; ii < res; ++ii) {
                texelBin.push_back(lattice::distanceBin(sh::cubeTexelDirection(sh::CubeFace(f), ii, j, res)));
                texelSolidAngle.push_back(sh::cubeTexelSolidAngle(ii, j, res));
            }
}

cubemap::CaptureOptions CaptureContext::captureOptions(std::size_t probe, bool normals) const {
    cubemap::CaptureOptions co;
    co.resolution = options.cubeRes;
    co.supersample = options.supersample;
    co.seed = streamSeed(options.seed, probe);
    co.recordNormals = normals;
    co.separateAreaLights = true;
    co.separateEnvironment = tracer.scene().environment.layer; // the sky layer (ProbeField::sky)
    co.environment = environment.get();
    return co;
}

void CaptureContext::forEachProbe(int pass, double residual, const std::function<void(std::size_t)>& work) const {
    const std::size_t chunk = std::max<std::size_t>(64, probes.size() / 100);
    for (std::size_t s = 0; s < probes.size(); s += chunk) {
        const std::size_t e = std::min(probes.size(), s + chunk);
        tbb::parallel_for(s, e, [&](std::size_t k) { work(probes[k]); });
        if (mProgress) mProgress(pass, e, probes.size(), residual);
    }
}

RadiosityState::RadiosityState(const lattice::ProbeField& field) : gather(field) {
    const std::size_t cells = field.probeCapacity() * std::size_t(field.coefficientCount());
    delta.assign(cells, glm::dvec3(0.0));
    current.assign(cells, glm::dvec3(0.0));
    previous.assign(cells, glm::dvec3(0.0));
    rays.assign(field.probeCapacity(), 0);
    firstRays.assign(field.probeCapacity(), 0);
    gather.hasGradients = false;
    gather.gradients.clear();
}

sh::RadianceSH probeAreaLights(const CaptureContext& ctx, const glm::dvec3& pos, std::uint64_t key) {
    // A stream of its own: the capture's jitter uses streamSeed(seed, key).
    SplitMix64 rng(streamSeed(streamSeed(ctx.options.seed, key), 0xa2ea11u));
    return cubemap::areaLightsSH(ctx.tracer, pos, ctx.options.order, kAreaLightSamples, rng, cubemap::LightSet::Baked);
}

ProbeChange probeChange(int order, std::span<const glm::dvec3> now, std::span<const glm::dvec3> before) {
    double a[18], b[18];
    axisIrradiance(order, now, a);
    axisIrradiance(order, before, b);
    double num = 0.0, den = 0.0;
    for (int k = 0; k < 18; ++k) {
        num += (a[k] - b[k]) * (a[k] - b[k]);
        den += a[k] * a[k];
    }
    return {std::sqrt(num), std::sqrt(den)};
}

double relativeChangeRms(const std::vector<ProbeChange>& probes) {
    if (probes.empty()) return 0.0;
    double mean = 0.0;
    for (const ProbeChange& p : probes) mean += p.size / double(probes.size());
    const double floor = kResidualFloor * mean;
    if (!(floor > 0.0)) return 0.0;
    double sum = 0.0;
    for (const ProbeChange& p : probes) {
        const double r = p.change / std::max(p.size, floor);
        sum += r * r;
    }
    return std::sqrt(sum / double(probes.size()));
}

glm::dvec3 probePosition(const lattice::ProbeField& field, std::size_t i) {
    return field.layout.position(field.probeCoord(i)) + glm::dvec3(glm::vec3(field.offsets[3 * i], field.offsets[3 * i + 1], field.offsets[3 * i + 2]));
}

namespace {

// A hit's key for the random streams of what it computes once (the same hit, the same
// stream, in every pass and on every thread).
std::uint64_t hitKey(const scene::Hit& h) {
    std::uint64_t key = 0;
    for (int a = 0; a < 3; ++a) key = key * 0x100000001b3ull ^ std::uint64_t(std::bit_cast<std::uint64_t>(h.position[a]));
    return key;
}

// The lights' irradiance at a surface hit: sphere and rect lights with kAreaSamples shadow
// rays each, delta lights exactly; seeded by the hit position, so the same hit gives the same
// value in every pass and on every thread.
glm::dvec3 hitLightIrradiance(const scene::RayTracer& tracer, const scene::Hit& h, std::uint64_t seed) {
    constexpr int kAreaSamples = 4;
    SplitMix64 rng(streamSeed(seed, hitKey(h)));
    return cubemap::lightIrradiance(tracer, h.position, h.shadingNormal, h.geometricNormal, rng, kAreaSamples);
}

HitConstants hitConstants(const scene::RayTracer& tracer, const scene::Hit& h, double gatherSpacing, std::uint64_t seed) {
    // Note [Near-field gather]: the occluded fraction a of the gather is replaced by the hit's
    // own exitant radiance, Le + ρ/π (E_lights + E_gather).
    const double a = nearFieldOcclusion(tracer, h, gatherSpacing, seed);
    const glm::dvec3 rho = tracer.albedo(h), el = hitLightIrradiance(tracer, h, seed);
    const glm::dvec3 le = tracer.scene().materials[h.material].emission;
    return {el + a * (kPi * le + rho * el), glm::dvec3(1.0) - a * (glm::dvec3(1.0) - rho)};
}

// Where and how a hit gathers (gatherIrradiance, and the hit replay's record of it): the SH
// alone, leak-aware, without gradients. The hit's own light sampling (hitLightIrradiance) has
// every light's direct light, runtime lights included, so their layer is not added again.
constexpr SampleOptions kGatherOptions{false, true, Layer::Baked};

} // namespace

GatherCorners gatherCorners(const scene::RayTracer& tracer, const lattice::ProbeField& gather, const scene::Hit& h) {
    // Note [Unseen gather]: lifted at most part way to the surface the normal meets, ...
    const glm::dvec3 ng = glm::dot(h.geometricNormal, h.shadingNormal) < 0.0 ? -h.geometricNormal : h.geometricNormal;
    const double lift = kGatherNormalBias * gather.layout.spacing;
    const scene::Ray up{glm::vec3(tracer.offsetFrom(h.position, ng, h.shadingNormal)), glm::vec3(h.shadingNormal), 0.0f,
                        float(lift / kGatherFreeFraction)};
    const scene::Hit above = tracer.intersect(up);
    GatherCorners g;
    g.position = h.position + std::min(lift, above.hit() ? kGatherFreeFraction * double(above.t) : lift) * h.shadingNormal;
    g.corners = sampleCorners(gather, g.position, h.shadingNormal, kGatherOptions);
    // ... and trusted only if one of its corners sees it.
    if (g.corners.seen >= kGatherUnseen) return g;
    for (int c = 0; c < g.corners.count; ++c)
        if (seesProbe(tracer, *g.corners.field, g.corners.index[c], g.position)) return g;
    g.corners.count = 0; // no corner sees the point: the field knows nothing of the light there
    return g;
}

glm::dvec3 gatherIrradiance(const scene::RayTracer& tracer, const lattice::ProbeField& gather, const scene::Hit& h) {
    const GatherCorners g = gatherCorners(tracer, gather, h);
    return g.corners.count == 0 ? glm::dvec3(0.0) : cornerIrradiance(gather, g.corners, g.position, h.shadingNormal, kGatherOptions);
}

double nearFieldOcclusion(const scene::RayTracer& tracer, const scene::Hit& h, double spacing, std::uint64_t seed) {
    SplitMix64 rng(streamSeed(streamSeed(seed, hitKey(h)), 0x4ea2f1e1du));
    const Frame frame = Frame::fromZ(h.shadingNormal);
    const glm::dvec3 ng = glm::dot(h.geometricNormal, h.shadingNormal) < 0.0 ? -h.geometricNormal : h.geometricNormal;
    int occluded = 0;
    for (int j = 0; j < kNearFieldRaysPerAxis; ++j)
        for (int i = 0; i < kNearFieldRaysPerAxis; ++i) {
            const double u = (i + rng.uniform()) / kNearFieldRaysPerAxis, v = (j + rng.uniform()) / kNearFieldRaysPerAxis;
            const glm::dvec3 d = cosineHemisphereDirection(frame, u, v);
            const scene::Ray r{glm::vec3(tracer.offsetFrom(h.position, ng, d)), glm::vec3(d), 0.0f, float(kNearFieldRange * spacing)};
            occluded += tracer.occluded(r) ? 1 : 0;
        }
    return double(occluded) / double(kNearFieldRays);
}

cubemap::SurfaceRadiance bounceRadiance(const scene::RayTracer& tracer, const lattice::ProbeField& gather, std::uint64_t seed) {
    return [&tracer, &gather, seed](const scene::Hit& h, const glm::dvec3&) {
        const HitConstants k = hitConstants(tracer, h, gather.layout.spacing, seed);
        const glm::dvec3 e = k.lights + k.nearField * gatherIrradiance(tracer, gather, h);
        return tracer.scene().materials[h.material].emission + tracer.albedo(h) / kPi * e;
    };
}

// Note [Hit replay]
// A bounce pass shades every surface hit of every probe's capture as
//     Le + albedo/π · (E_lights + Σ_c w_c Σ_k Â_k Y_k(n) L_c,k)
// where the sum is the gather (sampleIrradiance of RadiosityState::gather: no gradients, the
// baked layer, leak-aware). The probe, its rays, its hits, the lights at each hit (seeded by
// the hit) and the gather's corners and weights (fixed by pass 0's flags, offsets and
// distances) are the same in every pass; only the gather probes' SH L_c change. The first
// bounce pass therefore records per hit its texel, albedo/π (times its stratum's weight in the
// texel, cubemap::stratumWeights), corners, weights and Â_k Y_k(n)
// (HitReplay) and per texel everything else; each pass, the first included, then adds every
// hit's gather to its texel and projects, in float, with no ray cast. The result differs from
// the shaded capture only by float rounding of the gather (tested:
// Bake.HitReplayAgreesWithTheShadedCapture) and does not depend on the thread count.

namespace {

// The first bounce pass's capture of probe `slot` at `pos`, shading without the gather and
// recording what replayHits() needs; returns the rays cast.
std::uint64_t recordHits(const CaptureContext& ctx, const lattice::ProbeField& gather, const glm::dvec3& pos, std::size_t slot, HitReplay& rp) {
    const BakeOptions& o = ctx.options;
    if (!gather.levels.empty()) throw InternalError("bake: the hit replay gathers from a single-level field");
    const std::size_t n = std::size_t(gather.coefficientCount());
    // Recorded into per-thread scratch as large as every ray hitting, then copied at their
    // size: no reallocation while recording, no slack kept.
    thread_local std::vector<std::uint32_t> corner;
    thread_local std::vector<float> weight, cosine, albedo;
    thread_local std::vector<double> y, lobe, nearAlbedo;
    const std::size_t rays = ctx.texelBin.size() * std::size_t(o.supersample) * std::size_t(o.supersample);
    corner.resize(8 * rays), weight.resize(8 * rays), cosine.resize(n * rays), albedo.resize(3 * rays), nearAlbedo.resize(3 * rays), y.resize(n);
    lobe.resize(n); // Â_k, the clamped cosine's band factors
    for (std::size_t k = 0; k < n; ++k) lobe[k] = sh::clampedCosineCoefficient(sh::bandOf(int(k)));
    std::size_t hits = 0;
    const cubemap::SurfaceRadiance surface = [&](const scene::Hit& h, const glm::dvec3&) {
        if (hits >= rays) throw InternalError("bake: the hit replay recorded more hits than rays");
        const HitConstants hc = hitConstants(ctx.tracer, h, gather.layout.spacing, o.seed);
        const glm::dvec3 rho = ctx.tracer.albedo(h) / kPi;
        const SampleCorners cs = gatherCorners(ctx.tracer, gather, h).corners;
        for (int c = 0; c < 8; ++c) {
            corner[8 * hits + std::size_t(c)] = c < cs.count ? std::uint32_t(cs.index[c]) : 0u;
            weight[8 * hits + std::size_t(c)] = c < cs.count ? float(cs.weight[c]) : 0.0f;
        }
        sh::evalBasis(gather.order, h.shadingNormal, y);
        for (std::size_t k = 0; k < n; ++k) cosine[n * hits + k] = float(lobe[k] * y[k]);
        for (int ch = 0; ch < 3; ++ch) nearAlbedo[3 * hits + std::size_t(ch)] = rho[ch] * hc.nearField[ch]; // times the stratum's weight below
        ++hits;
        return ctx.tracer.scene().materials[h.material].emission + rho * hc.lights;
    };
    cubemap::CaptureOptions co = ctx.captureOptions(slot, false);
    co.recordSurfaceTexels = true;
    cubemap::Capture c = cubemap::renderCubeMap(ctx.tracer, pos, surface, co);
    if (c.surfaceTexel.size() != hits || c.surfaceWeight.size() != hits) throw InternalError("bake: the hit replay recorded a hit without its texel");
    for (std::size_t h = 0; h < 3 * hits; ++h) albedo[h] = float(nearAlbedo[h] * double(c.surfaceWeight[h / 3]));
    rp.texel = std::move(c.surfaceTexel);
    rp.texel.shrink_to_fit();
    rp.corner.assign(corner.begin(), corner.begin() + std::ptrdiff_t(8 * hits));
    rp.weight.assign(weight.begin(), weight.begin() + std::ptrdiff_t(8 * hits));
    rp.cosine.assign(cosine.begin(), cosine.begin() + std::ptrdiff_t(n * hits));
    rp.albedo.assign(albedo.begin(), albedo.begin() + std::ptrdiff_t(3 * hits));
    sh::RadianceSH lights(o.order);
    ctx.table.projectPlanar(c.lightRed, c.lightGreen, c.lightBlue, lights);
    rp.lights.assign(lights.coefficients().begin(), lights.coefficients().end());
    rp.baseRed = std::move(c.red);
    rp.baseGreen = std::move(c.green);
    rp.baseBlue = std::move(c.blue);
    return c.rays;
}

// The gather probes' SH as replayHits() reads it: per slot, each channel's n coefficients
// padded to `stride` (a multiple of 4, zeros after them), channel after channel, so that the
// sums over a probe are whole vectors.
struct PaddedGather {
    std::size_t n = 0, stride = 0;
    std::vector<float> sh;
    PaddedGather() = default;
    explicit PaddedGather(const lattice::ProbeField& gather)
        : n(std::size_t(gather.coefficientCount())), stride((n + 3) / 4 * 4), sh(gather.probeCapacity() * 3 * stride, 0.0f) {
        for (std::size_t i = 0; i < gather.probeCapacity(); ++i) {
            if (!gather.inLattice(i)) continue;
            const float* src = gather.shOf(i);
            for (std::size_t k = 0; k < n; ++k)
                for (std::size_t ch = 0; ch < 3; ++ch) sh[(3 * i + ch) * stride + k] = src[3 * k + ch];
        }
    }
};

// Adds every recorded hit's gather to its texel. kN > 0 fixes the coefficient count at
// compile time (the sums then stay in registers); kN = 0 reads it from `gather`.
template <std::size_t kN>
void addGather(const PaddedGather& gather, const HitReplay& rp, float* r, float* g, float* b) {
    const std::size_t n = kN > 0 ? kN : gather.n, stride = kN > 0 ? (kN + 3) / 4 * 4 : gather.stride, q = 3 * stride;
    for (std::size_t j = 0; j < rp.texel.size(); ++j) {
        float acc[3 * (kMaxFileOrder * kMaxFileOrder + 3)] = {};
        for (std::size_t c = 0; c < 8; ++c) { // unused corners weigh 0
            const float w = rp.weight[8 * j + c];
            const float* src = gather.sh.data() + std::size_t(rp.corner[8 * j + c]) * q;
            for (std::size_t m = 0; m < q; ++m) acc[m] += w * src[m];
        }
        const float* cy = &rp.cosine[n * j];
        float e[3] = {0.0f, 0.0f, 0.0f};
        for (std::size_t ch = 0; ch < 3; ++ch)
            for (std::size_t k = 0; k < n; ++k) e[ch] += cy[k] * acc[ch * stride + k];
        const std::uint32_t t = rp.texel[j];
        r[t] += rp.albedo[3 * j] * e[0];
        g[t] += rp.albedo[3 * j + 1] * e[1];
        b[t] += rp.albedo[3 * j + 2] * e[2];
    }
}

// The capture of a recorded probe under the gather, projected into `out` (without subtracting
// the area lights' texels).
void replayHits(const CaptureContext& ctx, const PaddedGather& gather, const HitReplay& rp, sh::RadianceSH& out) {
    thread_local std::vector<float> r, g, b;
    r = rp.baseRed;
    g = rp.baseGreen;
    b = rp.baseBlue;
    switch (gather.n) { // the bake's common orders with their sums unrolled
    case 4: addGather<4>(gather, rp, r.data(), g.data(), b.data()); break;
    case 9: addGather<9>(gather, rp, r.data(), g.data(), b.data()); break;
    case 16: addGather<16>(gather, rp, r.data(), g.data(), b.data()); break;
    default: addGather<0>(gather, rp, r.data(), g.data(), b.data());
    }
    ctx.table.projectPlanar(r, g, b, out);
}

} // namespace

std::uint64_t hitReplayBytes(std::size_t probes, const BakeOptions& resolved) {
    const std::uint64_t texels = 6ull * std::uint64_t(resolved.cubeRes) * std::uint64_t(resolved.cubeRes);
    const std::uint64_t rays = texels * std::uint64_t(resolved.supersample) * std::uint64_t(resolved.supersample);
    const std::uint64_t n = std::uint64_t(resolved.order) * std::uint64_t(resolved.order);
    const std::uint64_t perHit = sizeof(std::uint32_t) * 9 + sizeof(float) * (3 + 8 + n);
    return std::uint64_t(probes) * (texels * 3 * sizeof(float) + n * sizeof(glm::dvec3) + rays * perHit);
}

std::uint64_t lightCacheBytes(std::size_t probes, const BakeOptions& resolved) {
    const std::uint64_t rays = 6ull * std::uint64_t(resolved.cubeRes) * std::uint64_t(resolved.cubeRes) *
                               std::uint64_t(resolved.supersample) * std::uint64_t(resolved.supersample);
    return std::uint64_t(probes) * rays * sizeof(HitConstants);
}

PassReport capturePass(const CaptureContext& ctx, int pass, double residual, lattice::ProbeField& field, RadiosityState& state) {
    const auto start = std::chrono::steady_clock::now();
    const BakeOptions& o = ctx.options;
    const std::size_t n = std::size_t(field.coefficientCount());
    const double maxDistance = 2.0 * o.spacing;
    std::fill(state.rays.begin(), state.rays.end(), 0);
    if (state.cacheLights && state.lightCache.size() != field.probeCapacity()) state.lightCache.assign(field.probeCapacity(), {});
    if (state.replayHits && state.replay.size() != field.probeCapacity()) state.replay.assign(field.probeCapacity(), {});
    const PaddedGather padded = pass >= 1 && state.replayHits ? PaddedGather(state.gather) : PaddedGather();
    const auto capture = [&](std::size_t i) {
        if (pass >= 1 && state.replayHits) { // Note [Hit replay]; an invalid probe's capture is not used
            HitReplay& rp = state.replay[i];
            state.rays[i] = 0;
            sh::RadianceSH s(o.order);
            if (field.flags[i] & lattice::kProbeValid) {
                if (!rp.recorded()) state.rays[i] = recordHits(ctx, state.gather, probePosition(field, i), i, rp);
                replayHits(ctx, padded, rp, s);
                for (std::size_t k = 0; k < n; ++k) s[k] -= rp.lights[k];
            }
            for (std::size_t k = 0; k < n; ++k) state.current[i * n + k] = s[k];
            return;
        }
        glm::dvec3 pos = probePosition(field, i);
        // Passes ≥ 1: the probe, its rays and so its hits are the same in every pass, and so is
        // the lights' irradiance at each hit (seeded by the hit): the first bounce pass keeps it
        // per hit, in the order the capture shades them, and the later ones read it back, so
        // they cost the primary rays and the gather alone, with bit-identical results.
        std::vector<HitConstants>* cache = state.cacheLights ? &state.lightCache[i] : nullptr;
        const bool fill = cache && cache->empty();
        std::size_t cursor = 0;
        const cubemap::SurfaceRadiance bounce = [&](const scene::Hit& h, const glm::dvec3&) {
            HitConstants k;
            if (cache && !fill) {
                if (cursor >= cache->size()) throw InternalError("bake: a bounce pass shaded more hits than the one before it");
                k = (*cache)[cursor++];
            } else {
                k = hitConstants(ctx.tracer, h, state.gather.layout.spacing, o.seed);
                if (fill) cache->push_back(k);
            }
            const glm::dvec3 e = k.lights + k.nearField * gatherIrradiance(ctx.tracer, state.gather, h);
            return ctx.tracer.scene().materials[h.material].emission + ctx.tracer.albedo(h) / kPi * e;
        };
        cubemap::Capture c = pass == 0 ? cubemap::renderCubeMap(ctx.tracer, pos, ctx.captureOptions(i, false))
                                       : cubemap::renderCubeMap(ctx.tracer, pos, bounce, ctx.captureOptions(i, false));
        if (cache && !fill && cursor != cache->size()) throw InternalError("bake: a bounce pass shaded fewer hits than the one before it");
        std::uint64_t rays = c.rays;
        if (pass == 0) {
            Relocation r = relocate(ctx.tracer, pos, std::move(c), ctx.captureOptions(i, false), o.spacing, o.backFaceThreshold);
            rays += r.extraRays;
            field.flags[i] = r.valid ? std::uint8_t(lattice::kProbeValid | (r.relocated ? lattice::kProbeRelocated : 0)) : std::uint8_t(0);
            if (r.relocated)
                for (int a = 0; a < 3; ++a)
                    field.offsets[3 * i + std::size_t(a)] = float(r.position[a] - field.layout.position(field.probeCoord(i))[a]);
            pos = r.position;
            c = std::move(r.capture);
            leakStatistics(ctx, c, maxDistance, &field.distances[i * lattice::kDistanceBins * 2]);
            const sh::RadianceSH d = cubemap::analyticLightsSH(ctx.tracer, pos, o.order, false);
            const sh::RadianceSH area = probeAreaLights(ctx, pos, i);
            for (std::size_t k = 0; k < n; ++k) state.delta[i * n + k] = d[k] + area[k];
            runtimeLightVisibility(ctx.tracer, pos, field.visibilityOf(i));
            // An invalid probe's layers are its neighbours' (dilate.h): no search for it.
            if (field.hasEdgeDistances && r.valid) rays += runtimeLightEdgeDistance(ctx.tracer, pos, o.spacing, field.edgeDistanceOf(i));
        }
        sh::RadianceSH s(o.order), lights(o.order);
        if (field.flags[i] & lattice::kProbeValid) {
            ctx.table.projectPlanar(c.red, c.green, c.blue, s);
            ctx.table.projectPlanar(c.lightRed, c.lightGreen, c.lightBlue, lights);
            if (pass == 0 && field.hasSky) { // what pass 0 sees of the environment is its direct light
                sh::RadianceSH sky(o.order);
                ctx.table.projectPlanar(c.skyRed, c.skyGreen, c.skyBlue, sky);
                for (std::size_t k = 0; k < n; ++k)
                    for (int ch = 0; ch < 3; ++ch) field.skyOf(i)[3 * k + std::size_t(ch)] = float(sky[k][ch]);
            }
        }
        for (std::size_t k = 0; k < n; ++k) state.current[i * n + k] = s[k] - lights[k];
        state.rays[i] = rays;
    };
    Distribution* d = o.distribution;
    if (!d || d->size() == 1) {
        ctx.forEachProbe(pass, residual, capture);
    } else {
        // Each rank captures its share; then every rank has every probe's results
        // (nimbus/bake/distribution.h): what pass 0 measured and the pass's SH and rays.
        if (pass == 0) state.owner = shareByCost(std::vector<double>(ctx.probes.size(), 1.0), d->size());
        const std::size_t lights = field.runtimeLights.size();
        const StageShare share = distribute(
            d, "pass " + std::to_string(pass), state.owner, [&](std::size_t k) { capture(ctx.probes[k]); },
            [&](std::size_t k, ByteWriter& out) {
                const std::size_t i = ctx.probes[k];
                if (pass == 0) {
                    out.put(field.flags[i]);
                    out.putSpan(std::span<const float>(&field.offsets[3 * i], 3));
                    out.putSpan(std::span<const float>(&field.distances[i * lattice::kDistanceBins * 2], lattice::kDistanceBins * 2));
                    out.putSpan(std::span<const glm::dvec3>(&state.delta[i * n], n));
                    out.putSpan(std::span<const float>(field.visibilityOf(i), lights));
                    if (field.hasEdgeDistances) out.putSpan(std::span<const float>(field.edgeDistanceOf(i), lights));
                    if (field.hasSky) out.putSpan(std::span<const float>(field.skyOf(i), 3 * n));
                }
                out.putSpan(std::span<const glm::dvec3>(&state.current[i * n], n));
                out.put(state.rays[i]);
            },
            [&](std::size_t k, ByteReader& in) {
                const std::size_t i = ctx.probes[k];
                if (pass == 0) {
                    field.flags[i] = in.get<std::uint8_t>();
                    in.getSpan(std::span<float>(&field.offsets[3 * i], 3));
                    in.getSpan(std::span<float>(&field.distances[i * lattice::kDistanceBins * 2], lattice::kDistanceBins * 2));
                    in.getSpan(std::span<glm::dvec3>(&state.delta[i * n], n));
                    in.getSpan(std::span<float>(field.visibilityOf(i), lights));
                    if (field.hasEdgeDistances) in.getSpan(std::span<float>(field.edgeDistanceOf(i), lights));
                    if (field.hasSky) in.getSpan(std::span<float>(field.skyOf(i), 3 * n));
                }
                in.getSpan(std::span<glm::dvec3>(&state.current[i * n], n));
                state.rays[i] = in.get<std::uint64_t>();
            });
        state.shares.push_back(share);
    }
    if (pass == 0) state.firstRays = state.rays;
    if (pass == 0 && d && d->size() > 1) state.owner = sharedByFirstPass(ctx, state, d->size()); // from now on
    PassReport pr;
    pr.pass = pass;
    pr.residual = pass == 0 ? 1.0 : passResidual(ctx, field, state);
    for (std::size_t i : ctx.probes) pr.rays += state.rays[i];
    state.previous = state.current;
    updateGather(ctx, pass, field, state);
    pr.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return pr;
}

ProbeCapture captureProbe(const CaptureContext& ctx, const lattice::ProbeField& gather, const glm::dvec3& pos, double spacing, std::uint64_t key) {
    const BakeOptions& o = ctx.options;
    const cubemap::SurfaceRadiance bounce = bounceRadiance(ctx.tracer, gather, o.seed);
    const cubemap::CaptureOptions co = ctx.captureOptions(key, false);
    cubemap::Capture c = cubemap::renderCubeMap(ctx.tracer, pos, bounce, co);
    ProbeCapture out;
    out.rays = c.rays;
    Relocation r = relocate(ctx.tracer, pos, std::move(c), co, spacing, o.backFaceThreshold, &bounce);
    out.rays += r.extraRays;
    out.flags = r.valid ? std::uint8_t(lattice::kProbeValid | (r.relocated ? lattice::kProbeRelocated : 0)) : std::uint8_t(0);
    out.position = r.position;
    out.distances.resize(lattice::kDistanceBins * 2);
    leakStatistics(ctx, r.capture, 2.0 * spacing, out.distances.data());
    out.visibility.resize(gather.runtimeLights.size());
    runtimeLightVisibility(ctx.tracer, r.position, out.visibility.data());
    if (gather.hasEdgeDistances) { // an invalid probe's are its neighbours' (dilate.h)
        out.edgeDistance.assign(gather.runtimeLights.size(), 0.0f);
        if (r.valid) out.rays += runtimeLightEdgeDistance(ctx.tracer, r.position, spacing, out.edgeDistance.data());
    }
    const std::size_t n = std::size_t(o.order * o.order);
    out.sh.assign(n, glm::dvec3(0.0));
    if (r.valid) {
        sh::RadianceSH s(o.order), lights(o.order);
        ctx.table.projectPlanar(r.capture.red, r.capture.green, r.capture.blue, s);
        ctx.table.projectPlanar(r.capture.lightRed, r.capture.lightGreen, r.capture.lightBlue, lights);
        const sh::RadianceSH d = cubemap::analyticLightsSH(ctx.tracer, r.position, o.order, false);
        const sh::RadianceSH area = probeAreaLights(ctx, r.position, key);
        for (std::size_t k = 0; k < n; ++k) out.sh[k] = s[k] - lights[k] + d[k] + area[k];
        if (gather.hasSky) {
            sh::RadianceSH sky(o.order);
            ctx.table.projectPlanar(r.capture.skyRed, r.capture.skyGreen, r.capture.skyBlue, sky);
            out.sky = sky.coefficients();
        }
    }
    return out;
}

StageShare shareCaptures(const CaptureContext& ctx, const std::string& stage, std::size_t count,
                         const std::function<ProbeCapture(std::size_t)>& capture, std::vector<ProbeCapture>& captured) {
    Distribution* d = ctx.options.distribution;
    const std::vector<int> owner = shareByCost(std::vector<double>(count, 1.0), d ? d->size() : 1);
    return distribute(
        d, stage, owner, [&](std::size_t j) { captured[j] = capture(j); },
        [&](std::size_t j, ByteWriter& out) {
            const ProbeCapture& c = captured[j];
            out.put(c.flags);
            out.put(c.rays);
            out.put(c.position);
            for (const auto* v : {&c.distances, &c.visibility, &c.edgeDistance}) {
                out.put(std::uint64_t(v->size()));
                out.putSpan(std::span<const float>(*v));
            }
            for (const auto* v : {&c.sh, &c.sky}) {
                out.put(std::uint64_t(v->size()));
                out.putSpan(std::span<const glm::dvec3>(*v));
            }
        },
        [&](std::size_t j, ByteReader& in) {
            ProbeCapture& c = captured[j];
            c.flags = in.get<std::uint8_t>();
            c.rays = in.get<std::uint64_t>();
            c.position = in.get<glm::dvec3>();
            for (auto* v : {&c.distances, &c.visibility, &c.edgeDistance}) {
                v->resize(std::size_t(in.get<std::uint64_t>()));
                in.getSpan(std::span<float>(*v));
            }
            for (auto* v : {&c.sh, &c.sky}) {
                v->resize(std::size_t(in.get<std::uint64_t>()));
                in.getSpan(std::span<glm::dvec3>(*v));
            }
        },
        ctx.stages);
}


void composeProbes(const CaptureContext& ctx, const RadiosityState& state, lattice::ProbeField& field) {
    const std::size_t n = std::size_t(field.coefficientCount());
    for (std::size_t i : ctx.probes) {
        if (!(field.flags[i] & lattice::kProbeValid)) continue;
        for (std::size_t k = 0; k < n; ++k)
            for (int ch = 0; ch < 3; ++ch)
                field.shOf(i)[3 * k + std::size_t(ch)] = float(state.current[i * n + k][ch] + state.delta[i * n + k][ch]);
    }
}

} // namespace nimbus::bake
