// Stage: fill invalid probes from their neighbours (nimbus/bake/dilate.h).
#include <nimbus/bake/dilate.h>

#include <algorithm>
#include <utility>

namespace nimbus::bake {

std::size_t dilate(lattice::ProbeField& field, const std::vector<std::size_t>& probes) {
    const std::size_t n3 = std::size_t(field.coefficientCount()) * 3;
    const std::size_t nv = field.runtimeLights.size(); // the light layers' visibility, filled alike
    const std::size_t ns = field.hasSky ? n3 : 0;       // and the sky layer
    const std::size_t ne = field.hasEdgeDistances ? nv : 0; // and the shadow-edge distances
    std::size_t filled = 0;
    for (std::size_t i : probes) field.flags[i] &= std::uint8_t(~lattice::kProbeFilled);
    for (int round = 0; round < 4 * std::max({field.layout.dims.x, field.layout.dims.y, field.layout.dims.z}); ++round) {
        std::vector<std::pair<std::size_t, std::vector<float>>> fills;
        for (std::size_t i : probes) {
            if (field.flags[i] & (lattice::kProbeValid | lattice::kProbeFilled)) continue;
            const glm::ivec3 p = field.probeCoord(i);
            std::vector<float> sum(n3 + nv + ns + ne, 0.0f);
            int count = 0;
            for (const glm::ivec3 d : {glm::ivec3(1, 0, 0), glm::ivec3(-1, 0, 0), glm::ivec3(0, 1, 0), glm::ivec3(0, -1, 0),
                                       glm::ivec3(0, 0, 1), glm::ivec3(0, 0, -1)}) {
                const std::int64_t j = field.probeIndex(p + d);
                if (j < 0 || !(field.flags[std::size_t(j)] & (lattice::kProbeValid | lattice::kProbeFilled))) continue;
                for (std::size_t k = 0; k < n3; ++k) sum[k] += field.shOf(std::size_t(j))[k];
                for (std::size_t k = 0; k < nv; ++k) sum[n3 + k] += field.visibilityOf(std::size_t(j))[k];
                for (std::size_t k = 0; k < ns; ++k) sum[n3 + nv + k] += field.skyOf(std::size_t(j))[k];
                for (std::size_t k = 0; k < ne; ++k) sum[n3 + nv + ns + k] += field.edgeDistanceOf(std::size_t(j))[k];
                ++count;
            }
            if (count == 0) continue;
            for (float& v : sum) v /= float(count);
            fills.emplace_back(i, std::move(sum));
        }
        if (fills.empty()) break;
        for (auto& [i, v] : fills) {
            std::copy(v.begin(), v.begin() + std::ptrdiff_t(n3), field.shOf(i));
            std::copy(v.begin() + std::ptrdiff_t(n3), v.begin() + std::ptrdiff_t(n3 + nv), field.visibilityOf(i));
            std::copy(v.begin() + std::ptrdiff_t(n3 + nv), v.begin() + std::ptrdiff_t(n3 + nv + ns), field.skyOf(i));
            std::copy(v.begin() + std::ptrdiff_t(n3 + nv + ns), v.end(), field.edgeDistanceOf(i));
            field.flags[i] |= lattice::kProbeFilled;
            ++filled;
        }
    }
    return filled;
}

} // namespace nimbus::bake
