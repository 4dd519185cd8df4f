// nimbus/vdb/dense_grid.h — an OpenVDB float grid as a dense box of voxels, read and checked.
//
// A density grid (a cloud, a fog volume) is copied over the bounding box of its active voxels
// and tiles, then cropped to the voxels of non-zero density. Every way a file can be wrong is
// a FileError naming the file, the grid and what was expected: a missing grid (with the names
// the file has), values that are not float, no active voxel, non-uniform or non-axis-aligned
// voxels, a degenerate transform, a box beyond `maxVoxels` (counted before anything is
// allocated), a negative or non-finite density. The file is read through a stream that throws
// where a read fails (OpenVDB's own reader, given a cut file, allocates what it never read).
//
// Thread-safety: reentrant; calls openvdb::initialize() (idempotent and thread-safe).
#pragma once

#include <openvdb/openvdb.h>

#include <glm/vec3.hpp>

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace nimbus::vdb {

struct DenseGrid {
    glm::ivec3 dims{0};
    glm::dvec3 origin{0.0}; ///< world position of the centre of voxel (0, 0, 0) [m]
    double voxelSize = 1.0; ///< [m]
    std::vector<float> values; ///< x fastest, then y, then z

    std::size_t voxelCount() const { return std::size_t(dims.x) * std::size_t(dims.y) * std::size_t(dims.z); }
    std::size_t index(const glm::ivec3& p) const {
        return std::size_t(p.x) + std::size_t(dims.x) * (std::size_t(p.y) + std::size_t(dims.y) * std::size_t(p.z));
    }
};

/// A dense copy of `grid`'s active values, cropped to its non-zero densities; `where` starts
/// every message ("x.vdb: grid 'density'").
DenseGrid denseFromGrid(const openvdb::FloatGrid& grid, const std::string& where, std::size_t maxVoxels);

/// The float grid `gridName` of the OpenVDB file `path`, dense. `gridOption` is how the caller
/// names the grid's option, for the message when the file has no such grid ("--grid").
DenseGrid readDenseFloatGrid(const std::filesystem::path& path, const std::string& gridName, const std::string& gridOption,
                             std::size_t maxVoxels);

} // namespace nimbus::vdb
