#include <nimbus/runtime/froxels.h>

#include <nimbus/core/error.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace nimbus::runtime {

float FroxelGrid::sliceDistance(int k) const {
    if (k <= 0) return 0.0f;
    if (depth == 1) return farDistance;
    const float f = float(k - 1) / float(depth - 1);
    return nearDistance * std::pow(farDistance / nearDistance, f);
}

void validateFroxelGrid(const FroxelGrid& g) {
    if (g.width < 1 || g.height < 1 || g.depth < 1)
        NIMBUS_THROW(InvalidArgument("FroxelGrid: expected at least 1 froxel per axis, got " + std::to_string(g.width) + " x " +
                                     std::to_string(g.height) + " x " + std::to_string(g.depth)));
    if (!(g.nearDistance > 0.0f && g.nearDistance < g.farDistance && std::isfinite(g.farDistance)))
        NIMBUS_THROW(InvalidArgument("FroxelGrid: expected 0 < nearDistance < farDistance (finite), got " + std::to_string(g.nearDistance) +
                                     " and " + std::to_string(g.farDistance)));
}

void integrateFroxels(const FroxelGrid& grid, std::span<const glm::vec3> scattering, std::span<const float> extinction,
                      std::span<glm::vec4> out) {
    validateFroxelGrid(grid);
    const std::size_t n = grid.froxelCount();
    if (scattering.size() < n || extinction.size() < n || out.size() < n)
        NIMBUS_THROW(InvalidArgument("integrateFroxels: expected " + std::to_string(n) + " froxels in every span"));
    const std::size_t column = std::size_t(grid.width) * std::size_t(grid.height);
    // Columns advance together, slice by slice (unit stride in x); each froxel starts from the
    // one in front of it in `out`, so the pass allocates nothing.
    for (int k = 0; k < grid.depth; ++k) {
        const float length = grid.sliceDistance(k + 1) - grid.sliceDistance(k);
        const std::size_t base = std::size_t(k) * column;
        for (std::size_t c = 0; c < column; ++c) {
            const float sigma = std::max(0.0f, extinction[base + c]);
            const float tau = sigma * length;
            // ∫₀^Δ e^{−σt} dt = (1 − e^{−τ})/σ, through expm1 (1 − e^{−τ} cancels in float for
            // thin slices), and the slice's transmittance.
            const float stepT = std::exp(-tau);
            const float path = tau > 0.0f ? -std::expm1(-tau) / sigma : length;
            const glm::vec4 s = k == 0 ? glm::vec4(0.0f, 0.0f, 0.0f, 1.0f) : out[base - column + c];
            const glm::vec3 add = scattering[base + c] * (s.w * path);
            out[base + c] = glm::vec4(s.x + add.x, s.y + add.y, s.z + add.z, s.w * stepT);
        }
    }
}

glm::vec4 lookupFroxels(const FroxelGrid& grid, std::span<const glm::vec4> integrated, float u, float v, float distance) {
    if (!(distance > 0.0f)) return {0.0f, 0.0f, 0.0f, 1.0f};
    // The slice holding `distance` (the first whose far side is not before it) and where in it:
    // from the slicing's inverse, then stepped to the exact boundaries (float rounding).
    int k = 0;
    if (distance > grid.nearDistance && grid.depth > 1) {
        const float f = std::log(distance / grid.nearDistance) / std::log(grid.farDistance / grid.nearDistance);
        k = 1 + int(std::min(f, 1.0f) * float(grid.depth - 1)); // f < 1 beyond near; clamped before the int
    }
    while (k > 0 && grid.sliceDistance(k) >= distance) --k;
    while (k < grid.depth && grid.sliceDistance(k + 1) < distance) ++k;
    float f = 1.0f;
    if (k == grid.depth) k = grid.depth - 1;
    else f = std::clamp((distance - grid.sliceDistance(k)) / (grid.sliceDistance(k + 1) - grid.sliceDistance(k)), 0.0f, 1.0f);
    const auto column = [&](int x, int y) {
        const glm::vec4 before = k == 0 ? glm::vec4(0.0f, 0.0f, 0.0f, 1.0f) : integrated[grid.index(x, y, k - 1)];
        return before * (1.0f - f) + integrated[grid.index(x, y, k)] * f;
    };
    const float fx = std::clamp(u * float(grid.width) - 0.5f, 0.0f, float(grid.width - 1));
    const float fy = std::clamp(v * float(grid.height) - 0.5f, 0.0f, float(grid.height - 1));
    const int x0 = int(fx), y0 = int(fy);
    const int x1 = std::min(x0 + 1, grid.width - 1), y1 = std::min(y0 + 1, grid.height - 1);
    const float wx = fx - float(x0), wy = fy - float(y0);
    return (column(x0, y0) * (1.0f - wx) + column(x1, y0) * wx) * (1.0f - wy) + (column(x0, y1) * (1.0f - wx) + column(x1, y1) * wx) * wy;
}

} // namespace nimbus::runtime
