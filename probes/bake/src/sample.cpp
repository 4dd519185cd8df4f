// Trilinear, gradient-extrapolated and leak-aware sampling of a baked probe field
// (nimbus/bake/sample.h).
#include <nimbus/bake/sample.h>

#include <nimbus/lattice/leak_weights.h>
#include <nimbus/sh/convolution.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>

namespace nimbus::bake {

sh::RadianceSH sampleRadiance(const lattice::ProbeField& f, const glm::dvec3& pos, const glm::dvec3& normal,
                              const SampleOptions& o) {
    const int n = f.coefficientCount();
    sh::RadianceSH out(f.order);
    const lattice::LatticeLayout& L = f.layout;
    glm::ivec3 base;
    glm::dvec3 frac, clamped; // outside the lattice everything (gradients, leak weights) uses
    for (int a = 0; a < 3; ++a) { // the position clamped to it
        const double g = std::clamp((pos[a] - L.origin[a]) / L.spacing, 0.0, double(L.dims[a] - 1));
        clamped[a] = L.origin[a] + g * L.spacing;
        base[a] = std::min(int(std::floor(g)), std::max(0, L.dims[a] - 2));
        frac[a] = L.dims[a] == 1 ? 0.0 : g - base[a];
    }
    const bool useGradients = o.gradients && f.hasGradients;
    const bool leak = o.leakAware && f.hasDistances;
    const double nlen = glm::length(normal);
    double wsum = 0.0;
    // Two rounds at most: the trilinear weights, and — if every usable corner had zero weight
    // (a point exactly on the far face of a cell whose near corners are invalid) — equal
    // weights over the usable corners.
    for (int round = 0; round < 2 && wsum <= 0.0; ++round)
    for (int c = 0; c < 8; ++c) {
        const glm::ivec3 corner(c & 1, (c >> 1) & 1, (c >> 2) & 1);
        const glm::ivec3 p = base + corner;
        const std::int64_t idx = f.cornerProbe(base, c, lattice::ProbeField::usableFlags(leak));
        if (idx < 0) continue;
        const std::size_t i = std::size_t(idx);
        double w = 1.0;
        if (round == 0)
            for (int a = 0; a < 3; ++a) w *= corner[a] ? frac[a] : 1.0 - frac[a];
        if (w <= 0.0) continue;
        const glm::dvec3 probePos = L.position(p) + glm::dvec3(glm::vec3(f.offsets[3 * i], f.offsets[3 * i + 1], f.offsets[3 * i + 2]));
        if (leak) {
            // DDGI-style weights (Majercik et al. 2019): a wrapped normal term and Chebyshev's
            // bound on the chance that the probe sees the point, from the probe's hit-distance
            // mean and variance towards the point.
            const glm::dvec3 d = clamped - probePos;
            const double dist = glm::length(d);
            if (dist > lattice::kLeakCoincident * L.spacing) { // closer: the probe is at the point (as the runtime)
                const glm::dvec3 dir = d / dist;
                if (nlen > 0.0) {
                    const double wrap = 0.5 * (glm::dot(-dir, normal / nlen) + 1.0);
                    w *= wrap * wrap + lattice::kLeakWrapBias;
                }
                const int bin = lattice::distanceBin(dir);
                const double mean = double(f.distances[i * lattice::kDistanceBins * 2 + std::size_t(bin) * 2]);
                const double mean2 = double(f.distances[i * lattice::kDistanceBins * 2 + std::size_t(bin) * 2 + 1]);
                if (dist > mean) {
                    const double var = std::max(mean2 - mean * mean, lattice::kLeakVarianceFloor * L.spacing * L.spacing);
                    const double cheb = var / (var + (dist - mean) * (dist - mean));
                    w *= std::max(lattice::leakChebyshevPower(cheb), lattice::kLeakChebyshevFloor);
                }
            }
            w = std::max(w, lattice::kLeakWeightFloor);
        }
        const float* s = f.shOf(i);
        const float* g = useGradients ? f.gradientOf(i) : nullptr;
        const glm::dvec3 dx = clamped - probePos;
        for (int k = 0; k < n; ++k)
            for (int ch = 0; ch < 3; ++ch) {
                double v = double(s[3 * k + ch]);
                if (g) v += double(g[9 * k + 3 * ch]) * dx.x + double(g[9 * k + 3 * ch + 1]) * dx.y + double(g[9 * k + 3 * ch + 2]) * dx.z;
                out[std::size_t(k)][ch] += w * v;
            }
        wsum += w;
    }
    if (wsum > 0.0)
        for (auto& c : out.coefficients()) c /= wsum;
    return out;
}

glm::dvec3 sampleIrradiance(const lattice::ProbeField& f, const glm::dvec3& pos, const glm::dvec3& normal,
                            const SampleOptions& o) {
    return sh::irradiance(sampleRadiance(f, pos, normal, o), normal);
}

} // namespace nimbus::bake
