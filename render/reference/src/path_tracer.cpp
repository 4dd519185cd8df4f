#include <nimbus/reference/path_tracer.h>

#include <nimbus/core/constants.h>
#include <nimbus/core/sampling.h>

#include <nimbus/sh/projection.h>

#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/scene/medium.h>

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <span>

namespace nimbus::reference {

namespace {

using scene::Hit;
using scene::HitKind;
using scene::Light;
using scene::LightType;

class PathTracer {
public:
    PathTracer(const scene::RayTracer& tracer, const ReferenceOptions& o)
        : mT(tracer), mS(tracer.scene()), mO(o), mMedia(o.media ? std::span<const scene::Medium>(mS.media) : std::span<const scene::Medium>()),
          mShadows(mMedia.empty() ? cubemap::ShadowRays::Visibility : cubemap::ShadowRays::ThroughMedia) {}

    std::span<const scene::Medium> media() const { return mMedia; }

    glm::dvec3 directLight(const glm::dvec3& x, const glm::dvec3& n, const glm::dvec3& ng, SplitMix64& rng) const {
        return cubemap::lightIrradiance(mT, x, n, ng, rng, 1, true, mShadows);
    }
    /// The lights' share of S(x, v) = ∫ p_HG(ω·v; g) L(x, ω) dω.
    glm::dvec3 directInScattering(const glm::dvec3& x, const glm::dvec3& v, double g, SplitMix64& rng) const {
        return cubemap::lightInScattering(mT, x, v, g, rng, 1, mShadows);
    }

    /// Which of the media a collision at x found scatters, drawn in proportion to their
    /// extinction there (`mask`: those filling the ray at x).
    const scene::Medium& scatterer(std::uint64_t mask, const glm::dvec3& x, SplitMix64& rng) const {
        if (std::popcount(mask) == 1) return mMedia[std::size_t(std::countr_zero(mask))];
        double sigma[scene::kMaxMedia] = {}, total = 0.0;
        std::size_t last = 0;
        for (std::size_t i = 0; i < mMedia.size(); ++i)
            if (mask >> i & 1u) {
                sigma[i] = mMedia[i].extinctionAt(x);
                total += sigma[i];
                last = i;
            }
        double u = rng.uniform() * total;
        for (std::size_t i = 0; i < mMedia.size(); ++i)
            if (mask >> i & 1u && (u -= sigma[i]) < 0.0) return mMedia[i];
        return mMedia[last]; // rounding, or x a hair outside a box: the last of them
    }

    /// S(x, v) with the phase of `m`: the lights by next-event estimation, the rest by one
    /// path in a direction drawn from the phase (weight p/pdf = 1).
    glm::dvec3 inScattered(const glm::dvec3& x, const glm::dvec3& v, double g, SplitMix64& rng) const {
        return directInScattering(x, v, g, rng) + Li(x, henyeyGreensteinDirection(v, g, rng), false, rng);
    }

    // Radiance arriving at `o` from direction `d`. `seesAreaLights`: whether the first segment
    // counts area-light emission (false when the caller sampled the lights itself).
    // Through media, each segment draws a free-flight distance by inverting the exact optical
    // depth (scene::MediumRay): a collision short of the surface scatters (weight σ_s/σ_t,
    // the lights by next-event estimation through the media, the next direction from the
    // phase); otherwise the surface is reached with weight 1 (T / P(no collision) = 1).
    glm::dvec3 Li(glm::dvec3 o, glm::dvec3 d, bool seesAreaLights, SplitMix64& rng) const {
        glm::dvec3 throughput(1.0), L(0.0);
        for (int bounce = 0;; ++bounce) {
            const Hit h = mT.intersect(scene::Ray{glm::vec3(o), glm::vec3(d), 0.0f, std::numeric_limits<float>::infinity()});
            if (!mMedia.empty()) {
                const scene::MediumRay ray(mMedia, o, d, h.hit() ? double(h.t) : std::numeric_limits<double>::infinity());
                const scene::MediumRay::Collision c = ray.empty() ? scene::MediumRay::Collision{} : ray.distanceAt(-std::log1p(-rng.uniform()));
                if (c.media != 0 && std::isfinite(c.t)) {
                    if (mO.maxBounces >= 0 && bounce >= mO.maxBounces) break;
                    const glm::dvec3 x = o + c.t * d;
                    const scene::Medium& m = scatterer(c.media, x, rng);
                    throughput *= m.albedo;
                    if (throughput == glm::dvec3(0.0)) break;
                    L += throughput * directInScattering(x, d, m.g, rng);
                    const glm::dvec3 next = henyeyGreensteinDirection(d, m.g, rng);
                    if (!roulette(bounce, throughput, rng)) break;
                    o = x;
                    d = next;
                    continue;
                }
            }
            if (!h.hit()) {
                L += throughput * mS.environment.eval(d);
                break;
            }
            if (h.kind == HitKind::AreaLight) {
                if (bounce == 0 && seesAreaLights) L += throughput * mT.areaLightRadiance(h);
                break;
            }
            if (!h.frontFace) break; // the inside of a solid is black
            L += throughput * mS.materials[h.material].emission;
            if (mO.maxBounces >= 0 && bounce >= mO.maxBounces) break;
            const glm::dvec3 albedo = mT.albedo(h);
            if (albedo == glm::dvec3(0.0)) break;
            const glm::dvec3 n = h.shadingNormal;
            L += throughput * albedo / kPi * directLight(h.position, n, h.geometricNormal, rng);
            const glm::dvec3 next = cosineHemisphereDirection(n, rng);
            throughput *= albedo; // cos/π · π / (cos/π) with the cosine-weighted pdf
            if (!roulette(bounce, throughput, rng)) break;
            o = mT.offsetFrom(h.position, h.geometricNormal, next);
            d = next;
        }
        return L;
    }

private:
    // Russian roulette from rouletteDepth bounces on; false ends the path.
    bool roulette(int bounce, glm::dvec3& throughput, SplitMix64& rng) const {
        if (bounce + 1 < mO.rouletteDepth) return true;
        const double q = std::min(0.95, std::max({throughput.x, throughput.y, throughput.z}));
        if (rng.uniform() >= q) return false;
        throughput /= q;
        return true;
    }

    const scene::RayTracer& mT;
    const scene::Scene& mS;
    ReferenceOptions mO;
    std::span<const scene::Medium> mMedia;
    cubemap::ShadowRays mShadows;
};

struct Moments {
    std::vector<glm::dvec3> sum, sumSq;
};

// Runs `sample(rng, out)` options.samples times in seeded blocks and reduces in block order.
template <typename F>
Moments runBlocks(std::size_t width, const ReferenceOptions& o, F sample) {
    if (o.samples == 0) throw InvalidArgument("reference: samples: expected at least 1");
    const std::uint64_t blocks = (o.samples + kBlockSize - 1) / kBlockSize;
    std::vector<Moments> perBlock(blocks);
    tbb::parallel_for(std::uint64_t(0), blocks, [&](std::uint64_t b) {
        SplitMix64 rng(streamSeed(o.seed, b));
        Moments& m = perBlock[b];
        m.sum.assign(width, glm::dvec3(0.0));
        m.sumSq.assign(width, glm::dvec3(0.0));
        std::vector<glm::dvec3> v(width);
        const std::uint64_t end = std::min(o.samples, (b + 1) * kBlockSize);
        for (std::uint64_t s = b * kBlockSize; s < end; ++s) {
            sample(rng, v);
            for (std::size_t i = 0; i < width; ++i) {
                m.sum[i] += v[i];
                m.sumSq[i] += v[i] * v[i];
            }
        }
    });
    Moments total{std::vector<glm::dvec3>(width, glm::dvec3(0.0)), std::vector<glm::dvec3>(width, glm::dvec3(0.0))};
    for (const Moments& m : perBlock)
        for (std::size_t i = 0; i < width; ++i) {
            total.sum[i] += m.sum[i];
            total.sumSq[i] += m.sumSq[i];
        }
    return total;
}

glm::dvec3 standardError(const glm::dvec3& sum, const glm::dvec3& sumSq, double n) {
    const glm::dvec3 mean = sum / n;
    const glm::dvec3 var = glm::max(glm::dvec3(0.0), (sumSq / n - mean * mean) * (n / std::max(1.0, n - 1.0)));
    return glm::sqrt(var / n);
}

// The mean and standard error of a one-value estimate.
IrradianceEstimate scalarEstimate(const Moments& m, std::uint64_t samples) {
    IrradianceEstimate est;
    const double N = double(samples);
    est.mean = m.sum[0] / N;
    est.standardError = standardError(m.sum[0], m.sumSq[0], N);
    est.samples = samples;
    return est;
}

} // namespace

RadianceSHEstimate radianceSH(const scene::RayTracer& tracer, const glm::dvec3& p, int order, const ReferenceOptions& o) {
    sh::requireOrder(order, kMaxTestedShOrder, "reference::radianceSH");
    if (o.media && !tracer.scene().media.empty())
        throw InvalidArgument("reference::radianceSH: the scene has media, which its closed-form delta lights do not model; "
                              "expected options.media = false");
    const PathTracer pt(tracer, o);
    const std::size_t n = std::size_t(sh::coefficientCount(order));
    const Moments m = runBlocks(n, o, [&](SplitMix64& rng, std::vector<glm::dvec3>& out) {
        const glm::dvec3 w = uniformSphereDirection(rng);
        const glm::dvec3 L = pt.Li(p, w, true, rng) * (4.0 * kPi);
        thread_local std::vector<double> y;
        y.resize(n);
        sh::evalBasis(order, w, y);
        for (std::size_t i = 0; i < n; ++i) out[i] = L * y[i];
    });
    RadianceSHEstimate est;
    est.mean = sh::RadianceSH(order);
    est.standardError.resize(n);
    est.samples = o.samples;
    const double N = double(o.samples);
    // Delta lights are added exactly (their SH is a closed form), as the capture does.
    const sh::RadianceSH delta = cubemap::analyticLightsSH(tracer, p, order);
    for (std::size_t i = 0; i < n; ++i) {
        est.mean[i] = m.sum[i] / N + delta[i];
        est.standardError[i] = standardError(m.sum[i], m.sumSq[i], N);
    }
    return est;
}

IrradianceEstimate irradiance(const scene::RayTracer& tracer, const glm::dvec3& p, const glm::dvec3& nIn,
                              const ReferenceOptions& o) {
    const glm::dvec3 n = glm::normalize(nIn);
    const PathTracer pt(tracer, o);
    const Moments m = runBlocks(1, o, [&](SplitMix64& rng, std::vector<glm::dvec3>& out) {
        // Lights by next-event estimation at p, everything else through cosine-weighted rays
        // (which therefore ignore area lights: no energy twice).
        const glm::dvec3 direct = pt.directLight(p, n, n, rng);
        const glm::dvec3 w = cosineHemisphereDirection(n, rng);
        out[0] = direct + kPi * pt.Li(tracer.offsetFrom(p, n, w), w, false, rng);
    });
    return scalarEstimate(m, o.samples);
}

IrradianceEstimate inScattering(const scene::RayTracer& tracer, const glm::dvec3& p, const glm::dvec3& viewDir, double g,
                                const ReferenceOptions& o) {
    if (!(g > -1.0 && g < 1.0)) throw InvalidArgument("reference::inScattering: g: expected -1 < g < 1");
    const double len = glm::length(viewDir);
    if (!(len > 0.0) || !std::isfinite(len)) throw InvalidArgument("reference::inScattering: viewDir: expected a finite non-zero direction");
    const glm::dvec3 v = viewDir / len;
    const PathTracer pt(tracer, o);
    const Moments m = runBlocks(1, o, [&](SplitMix64& rng, std::vector<glm::dvec3>& out) { out[0] = pt.inScattered(p, v, g, rng); });
    return scalarEstimate(m, o.samples);
}

MediumEstimate mediumRadiance(const scene::RayTracer& tracer, const glm::dvec3& eye, const glm::dvec3& viewDir, double distance,
                              const ReferenceOptions& o) {
    const double len = glm::length(viewDir);
    if (!(len > 0.0) || !std::isfinite(len)) throw InvalidArgument("reference::mediumRadiance: viewDir: expected a finite non-zero direction");
    if (!(distance >= 0.0)) throw InvalidArgument("reference::mediumRadiance: distance: expected a non-negative distance (or infinity)");
    const glm::dvec3 v = viewDir / len;
    const PathTracer pt(tracer, o);
    const scene::MediumRay ray(pt.media(), eye, v, distance);
    const double tau = ray.opticalDepth();
    const double collides = -std::expm1(-tau); // 1 − e^{−τ}: the chance of a collision short of `distance`
    const Moments m = runBlocks(1, o, [&](SplitMix64& rng, std::vector<glm::dvec3>& out) {
        out[0] = glm::dvec3(0.0);
        if (!(collides > 0.0)) return;
        // A collision drawn from T(t) σ_t(t) / (1 − e^{−τ}) on [0, distance]: the estimate of
        // ∫ T σ_s S dt is then (1 − e^{−τ}) · (σ_s/σ_t) · S at the collision.
        const scene::MediumRay::Collision c = ray.distanceAt(-std::log1p(-rng.uniform() * collides));
        if (c.media == 0 || !std::isfinite(c.t)) return;
        const glm::dvec3 x = eye + c.t * v;
        const scene::Medium& med = pt.scatterer(c.media, x, rng);
        if (med.albedo == glm::dvec3(0.0)) return;
        out[0] = collides * med.albedo * pt.inScattered(x, v, med.g, rng);
    });
    MediumEstimate est;
    static_cast<IrradianceEstimate&>(est) = scalarEstimate(m, o.samples);
    est.transmittance = std::exp(-tau);
    return est;
}

} // namespace nimbus::reference
