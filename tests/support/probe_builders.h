// Synthetic probe fields for tests and benchmarks of the runtime sampler.
#pragma once

#include <nimbus/core/constants.h>
#include <nimbus/core/random.h>
#include <nimbus/lattice/probe_field.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

namespace nimbus::test {

/// A direction uniform on the sphere (float, as the runtime takes it).
inline glm::vec3 randomDirection(SplitMix64& rng) {
    const double z = 1 - 2 * rng.uniform(), phi = 2 * kPi * rng.uniform();
    return glm::vec3(glm::dvec3(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z));
}

// A synthetic field exercising every branch of the batch kernel: random SH and gradients,
// relocated, filled and invalid probes, unallocated bricks, random hit-distance statistics.
struct SyntheticMix {
    double invalid = 0.1;       ///< fraction of probes neither valid nor filled
    double filled = 0.1;        ///< fraction filled by dilation
    double missingBricks = 0.2; ///< fraction of bricks not allocated
};
inline lattice::ProbeField syntheticField(int order, glm::ivec3 dims, std::uint64_t seed, SyntheticMix mix = {}) {
    SplitMix64 rng(seed);
    lattice::ProbeField f;
    f.order = order;
    f.layout.origin = glm::dvec3(-1.0, 0.5, 2.0);
    f.layout.spacing = 0.4;
    f.layout.dims = dims;
    f.hasGradients = true;
    f.hasDistances = true;
    const glm::ivec3 bd = f.layout.brickDims();
    std::vector<glm::ivec3> bricks;
    for (int z = 0; z < bd.z; ++z)
        for (int y = 0; y < bd.y; ++y)
            for (int x = 0; x < bd.x; ++x)
                if (bd.x * bd.y * bd.z == 1 || rng.uniform() >= mix.missingBricks) bricks.emplace_back(x, y, z);
    f.allocate(bricks);
    for (float& v : f.sh) v = float(2 * rng.uniform() - 1);
    for (float& v : f.gradients) v = float(2 * rng.uniform() - 1);
    for (std::size_t i = 0; i < f.probeCapacity(); ++i) {
        const double u = rng.uniform();
        f.flags[i] = u < mix.invalid ? std::uint8_t(0) : u < mix.invalid + mix.filled ? std::uint8_t(lattice::kProbeFilled) : std::uint8_t(lattice::kProbeValid);
        if (rng.uniform() < 0.3) {
            f.flags[i] |= lattice::kProbeRelocated;
            for (int a = 0; a < 3; ++a) f.offsets[3 * i + std::size_t(a)] = float(0.1 * (2 * rng.uniform() - 1));
        }
        for (int bin = 0; bin < lattice::kDistanceBins; ++bin) {
            const float mean = float(0.05 + 0.6 * rng.uniform());
            f.distances[(i * lattice::kDistanceBins + std::size_t(bin)) * 2] = mean;
            f.distances[(i * lattice::kDistanceBins + std::size_t(bin)) * 2 + 1] = mean * mean * float(1 + 0.3 * rng.uniform());
        }
    }
    return f;
}

// Light layers for a field: a point lamp, a spot and a sun with a disc, and a random
// visibility per probe in [0, 1] (exact 0 and 1 included).
inline void addRuntimeLights(lattice::ProbeField& f, std::uint64_t seed) {
    SplitMix64 rng(seed);
    lattice::RuntimeLight lamp{lattice::RuntimeLightType::Point, "lamp", {0.2f, 1.5f, 2.5f}, {0.0f, -1.0f, 0.0f}, {10.0f, 9.0f, 8.0f}, 1.0f, 1.0f, 0.0f};
    lattice::RuntimeLight spot{lattice::RuntimeLightType::Spot, "spot", {-0.5f, 2.0f, 2.0f}, {0.6f, -0.8f, 0.0f}, {30.0f, 30.0f, 30.0f}, 0.94f, 0.82f, 0.0f};
    lattice::RuntimeLight sun{lattice::RuntimeLightType::Directional, "sun", {0.0f, 0.0f, 0.0f}, {0.0f, -0.8f, -0.6f}, {900.0f, 850.0f, 780.0f}, 1.0f, 1.0f, 0.0046f};
    f.runtimeLights = {lamp, spot, sun};
    f.visibility.resize(f.probeCapacity() * 3);
    for (float& v : f.visibility) {
        const double u = rng.uniform();
        v = u < 0.3 ? 0.0f : u < 0.6 ? 1.0f : float(rng.uniform());
    }
}

/// Shadow-edge distances for `f`'s runtime lights (what version 7 adds) on every level: random
/// within ± the level's spacing, the bounds themselves and 0 included.
inline void addEdgeDistances(lattice::ProbeField& f, std::uint64_t seed) {
    SplitMix64 rng(seed);
    for (std::size_t k = 0; k <= f.levels.size(); ++k) {
        lattice::ProbeField& l = f.level(k);
        l.hasEdgeDistances = true;
        l.edgeDistance.resize(l.probeCapacity() * f.runtimeLights.size());
        const float s = float(l.layout.spacing);
        for (float& d : l.edgeDistance) {
            const double u = rng.uniform();
            d = u < 0.1 ? s : u < 0.2 ? -s : u < 0.3 ? 0.0f : float(2 * rng.uniform() - 1) * s;
        }
    }
}

/// Sphere and rect light layers appended to `f`'s (a 20 cm ball, a one-sided 0.5 × 0.25 m
/// panel and a two-sided copy of it: what version 6 adds), every visibility 0.75.
inline void addAreaRuntimeLights(lattice::ProbeField& f) {
    lattice::RuntimeLight ball, panel;
    ball.type = lattice::RuntimeLightType::Sphere;
    ball.name = "ball";
    ball.position = {0.5f, 2.0f, 1.0f};
    ball.radius = 0.2f;
    ball.intensity = {5.0f, 4.0f, 3.0f};
    panel.type = lattice::RuntimeLightType::Rect;
    panel.name = "panel";
    panel.position = {1.0f, 2.9f, 1.0f};
    panel.edgeU = {0.5f, 0.0f, 0.0f};
    panel.edgeV = {0.0f, 0.0f, 0.25f};
    panel.intensity = {20.0f, 20.0f, 18.0f};
    lattice::RuntimeLight sheet = panel;
    sheet.name = "sheet";
    sheet.twoSided = true;
    f.runtimeLights.insert(f.runtimeLights.end(), {ball, panel, sheet});
    f.visibility.assign(f.probeCapacity() * f.runtimeLights.size(), 0.75f);
    for (lattice::ProbeField& l : f.levels) {
        l.runtimeLights = f.runtimeLights;
        l.visibility.assign(l.probeCapacity() * f.runtimeLights.size(), 0.75f);
    }
}

/// The bytes of `f` (distances, no runtime lights, no levels) as a version 1 file with the
/// 2×2-bin distance statistics `legacy` (lattice::kLegacyDistanceBins × 2 per probe): what
/// nimbus wrote before version 4. Made from today's file by rewriting its distances block,
/// dropping version 4's level count and redoing the checksum.
inline std::vector<std::uint8_t> versionOneBytes(const lattice::ProbeField& f, const std::vector<float>& legacy) {
    const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(f);
    const std::size_t tail = 4 + 8, block = f.distances.size() * 4; // distances, u32 level count, checksum
    std::vector<std::uint8_t> old(bytes.begin(), bytes.end() - std::ptrdiff_t(tail + block));
    for (float v : legacy) {
        std::uint8_t b[4];
        std::memcpy(b, &v, 4);
        old.insert(old.end(), b, b + 4);
    }
    old[8] = 1;
    const std::uint64_t sum = fnv1a64(old.data(), old.size());
    for (int k = 0; k < 8; ++k) old.push_back(std::uint8_t(sum >> (8 * k)));
    return old;
}

} // namespace nimbus::test
