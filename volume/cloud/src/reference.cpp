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


} // namespace

ScatterEstimate referenceScattered(const Medium& input, const glm::dvec3& x, const sh::RadianceSH& lighting, std::uint64_t samples,
                                   std::uint64_t seed, int maxScatterings) {
    validate(input, "reference medium");
    if (samples == 0) throw InvalidArgument("referenceScattered: samples: expected > 0");
    const Medium m = effectiveMedium(input);
    float maxDensity = 0.0f;
    for (float d : m.density) maxDensity = std::max(maxDensity, d);
    const double majorant = m.extinction(maxDensity);
    sh::requireOrder(lighting.order(), kMaxFileOrder, "referenceScattered: lighting"); // the stack buffer below
    const int order = lighting.order(), n = order * order;
    auto environment = [&](const glm::dvec3& dir) {
        double y[kMaxFileOrder * kMaxFileOrder];
        sh::evalBasis(order, dir, std::span<double>(y, std::size_t(n)));
        glm::dvec3 L(0.0);
        for (int k = 0; k < n; ++k) L += lighting[k] * y[k];
        return L;
    };
    // Radiance arriving at p from direction d (the path travels along d, against the light).
    auto incoming = [&](glm::dvec3 p, glm::dvec3 d, SplitMix64& rng) {
        int scatterings = 0;
        for (int guard = 0; guard < 100000; ++guard) {
            double tEnter = 0.0, tExit = 0.0;
            if (majorant <= 0.0 || !clipToMedium(m, p, d, tEnter, tExit)) return environment(d);
            double t = 0.0;
            bool collided = false;
            while (true) {
                t += -std::log(1.0 - rng.uniform()) / majorant;
                if (t >= tExit) break;
                if (rng.uniform() * majorant < extinctionAt(m, p + t * d)) {
                    collided = true;
                    break;
                }
            }
            if (!collided) return environment(d);
            if (maxScatterings >= 0 && scatterings >= maxScatterings) return glm::dvec3(0.0);
            if (rng.uniform() >= m.albedo) return glm::dvec3(0.0); // absorbed
            ++scatterings;
            p += t * d;
            d = uniformSphereDirection(rng);
        }
        return glm::dvec3(0.0);
    };
    constexpr std::uint64_t kBlock = 256;
    const std::uint64_t blocks = (samples + kBlock - 1) / kBlock;
    std::vector<glm::dvec3> sum(blocks), sum2(blocks);
    tbb::parallel_for(std::uint64_t(0), blocks, [&](std::uint64_t b) {
        SplitMix64 rng(streamSeed(seed, b));
        const std::uint64_t end = std::min(samples, (b + 1) * kBlock);
        for (std::uint64_t s = b * kBlock; s < end; ++s) {
            const glm::dvec3 v = m.albedo * incoming(x, uniformSphereDirection(rng), rng);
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

} // namespace nimbus::cloud
