// nimbus/cloud/medium.h — a participating medium on a dense voxel box.
//
// Conventions (docs/cloud.md). World space in metres, +Y up. Voxel (i, j, k) of the box has
// its centre at origin + voxelSize · (i, j, k) and density density[i + dims.x (j + dims.y k)].
// Extinction σ_t = densityScale · density [1/m]; scattering σ_s = albedo · σ_t. The phase
// function is isotropic; a Henyey–Greenstein asymmetry g is applied by the similarity
// relation (σ_s' = σ_s (1 − g), see effectiveMedium()), which keeps the transfer diffuse
// (view-independent), as Sloan et al.'s clouds are.
//
// The box is the bounding box of the input's active voxels; voxels of zero density inside
// it are empty: they carry no transfer and cost only a step of each sweep.
//
// Thread-safety: a Medium is a value.
#pragma once

#include <glm/vec3.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace nimbus::cloud {

/// Largest dense box a medium may span (1024³ voxels, 4 GiB of density): the procedural
/// cloud's largest resolution, and the bound loadMedium checks before allocating.
inline constexpr std::size_t kMaxMediumVoxels = std::size_t(1) << 30;

struct Medium {
    glm::ivec3 dims{0};
    glm::dvec3 origin{0.0};  ///< centre of voxel (0, 0, 0) [m]
    double voxelSize = 1.0;  ///< [m]
    std::vector<float> density;
    double densityScale = 1.0; ///< σ_t = densityScale · density [1/m]
    double albedo = 0.9;       ///< single-scattering albedo σ_s / σ_t, in [0, 1]
    double g = 0.0;            ///< Henyey–Greenstein asymmetry, in (−1, 1)

    std::size_t voxelCount() const { return std::size_t(dims.x) * std::size_t(dims.y) * std::size_t(dims.z); }
    std::size_t index(const glm::ivec3& p) const {
        return std::size_t(p.x) + std::size_t(dims.x) * (std::size_t(p.y) + std::size_t(dims.y) * std::size_t(p.z));
    }
    glm::ivec3 coord(std::size_t i) const {
        const std::size_t x = std::size_t(dims.x), xy = x * std::size_t(dims.y);
        return {int(i % x), int((i / x) % std::size_t(dims.y)), int(i / xy)};
    }
    glm::dvec3 position(const glm::ivec3& p) const { return origin + voxelSize * glm::dvec3(p); }
    glm::dvec3 centre() const { return origin + 0.5 * voxelSize * glm::dvec3(dims - 1); }
    /// Extinction σ_t [1/m] of a density value, and of voxel i: the one place density becomes
    /// extinction.
    double extinction(float densityValue) const { return densityScale * double(densityValue); }
    double extinction(std::size_t i) const { return extinction(density[i]); }
    /// Voxels with density > 0.
    std::size_t activeCount() const;
};

/// Reads a float density grid from an OpenVDB file. Throws nimbus::FileError naming the file
/// and the problem: missing or unreadable file, no grid `gridName` (listing the grids the file
/// has, with their types), a grid that is not float, an empty grid, non-uniform or rotated
/// voxels, NaN, infinite or negative densities (naming the voxel).
Medium loadMedium(const std::filesystem::path& file, const std::string& gridName = "density");

/// Checks a medium built in code (dims and density size agree, voxel size > 0, densities
/// finite and ≥ 0, albedo in [0, 1], g in (−1, 1), density scale finite and ≥ 0). Throws
/// nimbus::InvalidArgument naming `what` and the field.
void validate(const Medium& medium, const std::string& what);

struct ProceduralOptions {
    int resolution = 64;       ///< voxels along the longest axis
    double size = 10.0;        ///< [m] the cloud's longest extent
    std::uint64_t seed = 1;
};
/// A cumulus-like cloud: a union of level-set spheres (OpenVDB's level-set tools) turned into
/// a fog volume and eroded by fractal noise. Deterministic in `seed`.
Medium proceduralCloud(const ProceduralOptions& options = {});

/// A homogeneous sphere of extinction `sigma` [1/m] and radius `radius` [m] centred in a cube
/// of `resolution`³ voxels spanning 2.2 radii; boundary voxels hold their covered fraction
/// (8³ subsamples), so the voxelised sphere has the right volume. For tests and benchmarks.
Medium homogeneousSphere(int resolution, double radius, double sigma, double albedo);

/// The densest voxel's optical depth across one voxel, σ_t,max · h (of the medium as given).
double maxVoxelOpticalDepth(const Medium& medium);

/// The same continuous medium on a grid `factor` times finer per axis: each fine voxel takes
/// the trilinear density at its centre, the box keeps its extent (centres ± half a voxel).
/// The factor is odd, so that a fine centre sits on every coarse one and the fine trilinear
/// medium is the coarse one (an even factor smooths the kinks at the coarse centres: 2× made a
/// sharp-edged sphere 2.5% more opaque). Throws nimbus::InvalidArgument when the factor is not
/// odd and 1 to 15, or the fine box would exceed kMaxMediumVoxels.
Medium refineMedium(const Medium& medium, int factor);

/// The isotropic medium equivalent to `m` under the similarity relation: σ_t' = σ_t (1 − a g),
/// a' = a (1 − g) / (1 − a g), g' = 0.
Medium effectiveMedium(const Medium& m);

} // namespace nimbus::cloud
