#include <nimbus/cloud/render.h>

#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/core/sampling.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/projection.h>

#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace nimbus::cloud {

namespace {

// Delta tracking through the effective medium, shared by the two references below.
struct Tracker {
    const Medium& m;
    const sh::RadianceSH& lighting;
    double majorant = 0.0;
    int maxScatterings = -1;

    glm::dvec3 environment(const glm::dvec3& dir) const {
        const int order = lighting.order(), n = order * order;
        double y[kMaxFileOrder * kMaxFileOrder];
        sh::evalBasis(order, dir, std::span<double>(y, std::size_t(n)));
        glm::dvec3 L(0.0);
        for (int k = 0; k < n; ++k) L += lighting[k] * y[k];
        return L;
    }

    // Delta tracking from p along d against the majorant: true with the distance t of the first
    // real collision, false when the path leaves the medium first.
    bool collide(const glm::dvec3& p, const glm::dvec3& d, SplitMix64& rng, double& t) const {
        double tEnter = 0.0, tExit = 0.0;
        t = 0.0;
        if (!(majorant > 0.0) || !clipToMedium(m, p, d, tEnter, tExit)) return false;
        while (true) {
            t += -std::log(1.0 - rng.uniform()) / majorant;
            if (t >= tExit) return false;
            if (rng.uniform() * majorant < extinctionAt(m, p + t * d)) return true;
        }
    }

    // Radiance arriving at p from direction d (the path travels along d, against the light),
    // `scatterings` scatterings already made; without `background`, a path that leaves the
    // medium before its first collision brings nothing (the scattered part only).
    glm::dvec3 incoming(glm::dvec3 p, glm::dvec3 d, SplitMix64& rng, int scatterings, bool background) const {
        for (int guard = 0; guard < 100000; ++guard) {
            double t = 0.0;
            const bool collided = collide(p, d, rng, t);
            if (!collided) return background || guard > 0 ? environment(d) : glm::dvec3(0.0);
            if (maxScatterings >= 0 && scatterings >= maxScatterings) return glm::dvec3(0.0);
            if (rng.uniform() >= m.albedo) return glm::dvec3(0.0); // absorbed
            ++scatterings;
            p += t * d;
            d = uniformSphereDirection(rng);
        }
        return glm::dvec3(0.0);
    }
};

Tracker makeTracker(const Medium& m, const sh::RadianceSH& lighting, int maxScatterings) {
    float maxDensity = 0.0f;
    for (float d : m.density) maxDensity = std::max(maxDensity, d);
    sh::requireOrder(lighting.order(), kMaxFileOrder, "cloud reference: lighting"); // the stack buffer of environment()
    return Tracker{m, lighting, m.extinction(maxDensity), maxScatterings};
}

// Mean and standard error of `samples` draws of f(rng), in blocks of 256 with one stream
// each: deterministic for a seed, whatever the thread count.
template <class Draw>
ScatterEstimate estimate(std::uint64_t samples, std::uint64_t seed, Draw&& draw) {
    constexpr std::uint64_t kBlock = 256;
    const std::uint64_t blocks = (samples + kBlock - 1) / kBlock;
    std::vector<glm::dvec3> sum(blocks), sum2(blocks);
    tbb::parallel_for(std::uint64_t(0), blocks, [&](std::uint64_t b) {
        SplitMix64 rng(streamSeed(seed, b));
        const std::uint64_t end = std::min(samples, (b + 1) * kBlock);
        for (std::uint64_t s = b * kBlock; s < end; ++s) {
            const glm::dvec3 v = draw(rng);
            sum[b] += v;
            sum2[b] += v * v;
        }
    });
    glm::dvec3 s(0.0), s2(0.0);
    for (std::uint64_t b = 0; b < blocks; ++b) {
        s += sum[b];
        s2 += sum2[b];
    }
    ScatterEstimate e;
    const double N = double(samples);
    e.mean = s / N;
    e.standardError = glm::sqrt(glm::max(s2 / N - e.mean * e.mean, glm::dvec3(0.0)) / N);
    return e;
}

} // namespace

ScatterEstimate referenceScattered(const Medium& input, const glm::dvec3& x, const sh::RadianceSH& lighting, std::uint64_t samples,
                                   std::uint64_t seed, int maxScatterings) {
    validate(input, "reference medium");
    if (samples == 0) throw InvalidArgument("referenceScattered: samples: expected > 0");
    const Medium m = effectiveMedium(input);
    const Tracker tracker = makeTracker(m, lighting, maxScatterings);
    // J(x) = a ∫ L(x, ω) dω / 4π: the radiance arriving from a uniform direction, background
    // included (the light reaching x unscattered is J's direct part).
    return estimate(samples, seed, [&](SplitMix64& rng) {
        return m.albedo * tracker.incoming(x, uniformSphereDirection(rng), rng, 0, true);
    });
}

ScatterEstimate referenceRadiance(const Medium& input, const glm::dvec3& origin, const glm::dvec3& dir, const sh::RadianceSH& lighting,
                                  std::uint64_t samples, std::uint64_t seed) {
    validate(input, "reference medium");
    if (samples == 0) throw InvalidArgument("referenceRadiance: samples: expected > 0");
    const Medium m = effectiveMedium(input);
    const Tracker tracker = makeTracker(m, lighting, -1);
    const glm::dvec3 d = glm::normalize(dir);
    // The camera ray's first collision, then what it scatters towards the eye; a ray that
    // leaves unscattered brings nothing (the background is not the cloud's light).
    return estimate(samples, seed, [&](SplitMix64& rng) { return tracker.incoming(origin, d, rng, 0, false); });
}

ScatterEstimate referenceRadianceHG(const Medium& m, const glm::dvec3& origin, const glm::dvec3& dir, const sh::RadianceSH& sky,
                                    const DeltaSun& sun, std::uint64_t samples, std::uint64_t seed) {
    validate(m, "reference medium");
    if (samples == 0) throw InvalidArgument("referenceRadianceHG: samples: expected > 0");
    const Tracker tracker = makeTracker(m, sky, -1);
    const double majorant = tracker.majorant;
    const glm::dvec3 toSun = glm::normalize(sun.direction), d0 = glm::normalize(dir);
    // Transmittance from p towards the sun, by ratio tracking against the majorant (unbiased).
    auto sunTransmittance = [&](const glm::dvec3& p, SplitMix64& rng) {
        double t0 = 0.0, t1 = 0.0;
        if (!clipToMedium(m, p, toSun, t0, t1)) return 1.0;
        double T = 1.0, t = 0.0;
        while (true) {
            t += -std::log(1.0 - rng.uniform()) / majorant;
            if (t >= t1) return T;
            T *= 1.0 - extinctionAt(m, p + t * toSun) / majorant;
        }
    };
    return estimate(samples, seed, [&](SplitMix64& rng) {
        glm::dvec3 L(0.0), p = origin, d = d0;
        for (int scatterings = 0; scatterings < 100000; ++scatterings) {
            double t = 0.0;
            const bool collided = tracker.collide(p, d, rng, t);
            if (!collided) {
                if (scatterings > 0) L += tracker.environment(d);
                break;
            }
            if (rng.uniform() >= m.albedo) break; // absorbed
            p += t * d;
            // The sun's light, travelling along −toSun, scattered into −d (towards the eye):
            // the scattering angle's cosine is dot(toSun, d).
            L += sun.irradiance * henyeyGreenstein(glm::dot(toSun, d), m.g) * sunTransmittance(p, rng);
            d = henyeyGreensteinDirection(d, m.g, rng);
        }
        return L;
    });
}

} // namespace nimbus::cloud
