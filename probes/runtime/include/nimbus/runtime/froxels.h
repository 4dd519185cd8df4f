// nimbus/runtime/froxels.h — a camera's froxel grid of fog: where its froxels are, and the
// front-to-back integration of their in-scattering (Wronski 2014, "Volumetric fog"; Hillaire
// 2015, "Physically based and unified volumetric rendering in Frostbite").
//
// The grid: width × height columns, one per pixel tile, each along its centre ray from the eye,
// cut into `depth` slices by distance along that ray [m] (not view-space z). Slice k spans
// [sliceDistance(k), sliceDistance(k + 1)]: the first slice starts at the eye, the others are
// spaced exponentially from `nearDistance` to `farDistance`, so near froxels are short and far
// ones long, as the eye resolves them. Froxel (x, y, k) is element (k · height + y) · width + x.
//
// What an engine does each frame: per froxel, the medium's extinction σ_t and its scattering
// σ_s · S (ProbeVolume::inScatteringBatch at froxelCentre() gives S), then integrateFroxels();
// a pixel at distance D along its ray then reads lookupFroxels() and shows
// fog.rgb + fog.a · (what lies at D). The fog render of `nimbus cloud render --probes` does
// exactly this (docs/fog.md).
//
// Thread-safety: plain functions over the caller's arrays.
#pragma once

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <cstddef>
#include <span>

namespace nimbus::runtime {

struct FroxelGrid {
    int width = 160, height = 90, depth = 64;
    float nearDistance = 0.5f; ///< [m] where the exponential slices start (the first slice is [0, near])
    float farDistance = 64.0f; ///< [m] the last slice's far side

    std::size_t froxelCount() const { return std::size_t(width) * std::size_t(height) * std::size_t(depth); }
    std::size_t index(int x, int y, int k) const { return (std::size_t(k) * std::size_t(height) + std::size_t(y)) * std::size_t(width) + std::size_t(x); }
    /// The distance along a column's ray where slice k starts (k = depth: where the last ends).
    float sliceDistance(int k) const;
    /// Where froxel slice k's centre lies along its ray: the middle of the slice.
    float sliceCentre(int k) const { return 0.5f * (sliceDistance(k) + sliceDistance(k + 1)); }
};

/// Throws InvalidArgument unless the grid has at least one froxel per axis and
/// 0 < nearDistance < farDistance, all finite.
void validateFroxelGrid(const FroxelGrid& grid);

/// Integrates each column front to back: `scattering` (σ_s · S per froxel, rgb, W·m⁻³·sr⁻¹) and
/// `extinction` (σ_t per froxel, 1/m), both constant within a froxel, into `out` per froxel:
/// rgb = the radiance the medium adds between the eye and the froxel's far side, a = the
/// transmittance from the eye to there. Each slice's step is exact for constant properties:
///     L += T · σ_s S · (1 − e^{−σ_t Δ}) / σ_t,   T *= e^{−σ_t Δ}
/// (1 − e^{−σ_t Δ} through expm1, accurate for thin slices), so a dense slice cannot add more
/// light than it could scatter. All spans hold froxelCount() elements.
void integrateFroxels(const FroxelGrid& grid, std::span<const glm::vec3> scattering, std::span<const float> extinction,
                      std::span<glm::vec4> out);

/// The integrated fog a pixel sees at distance `distance` along its ray, at screen position
/// (u, v) in [0, 1]² (column x's centre is at u = (x + ½)/width): bilinear between the four
/// nearest columns (clamped at the screen's edges) and linear within the slice that holds the
/// distance — what a GPU's trilinear fetch of the integrated grid gives. (0, 0, 0, 1) at the
/// eye; the last slice's value beyond farDistance.
glm::vec4 lookupFroxels(const FroxelGrid& grid, std::span<const glm::vec4> integrated, float u, float v, float distance);

} // namespace nimbus::runtime
