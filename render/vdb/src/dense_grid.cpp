#include <nimbus/vdb/dense_grid.h>

#include <nimbus/core/binary_io.h>
#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/core/library_error.h>

#include <openvdb/io/Stream.h>

#include <glm/common.hpp>
#include <glm/vector_relational.hpp>

#include <cmath>
#include <fstream>
#include <sstream>

namespace nimbus::vdb {

namespace {

std::string coordText(const openvdb::Coord& c) {
    return "(" + std::to_string(c.x()) + ", " + std::to_string(c.y()) + ", " + std::to_string(c.z()) + ")";
}

bool isFinite(const glm::dvec3& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

} // namespace

DenseGrid denseFromGrid(const openvdb::FloatGrid& grid, const std::string& where, std::size_t maxVoxels) {
    const openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    DenseGrid m;
    // The dense box spans every active voxel and tile: far-apart voxels or one huge tile
    // would ask for more memory than exists. Counted in double before anything is allocated.
    const double span[3] = {double(box.max().x()) - double(box.min().x()) + 1.0, double(box.max().y()) - double(box.min().y()) + 1.0,
                            double(box.max().z()) - double(box.min().z()) + 1.0};
    if (!(span[0] * span[1] * span[2] <= double(maxVoxels)) || !(span[0] <= 65536 && span[1] <= 65536 && span[2] <= 65536))
        throw FileError(where + ": active voxels span " + formatNumber(span[0]) + " x " + formatNumber(span[1]) + " x " + formatNumber(span[2]) +
                        " voxels; expected a dense box of at most " + std::to_string(maxVoxels) + " voxels and 65536 per axis");
    const openvdb::Coord dim = box.dim();
    m.dims = glm::ivec3(dim.x(), dim.y(), dim.z());
    m.voxelSize = grid.voxelSize()[0];
    const openvdb::Vec3d o = grid.indexToWorld(box.min());
    m.origin = glm::dvec3(o.x(), o.y(), o.z());
    // A transform OpenVDB holds can still be degenerate: a NaN translation, or a scale that
    // overflows to infinity or underflows to zero. Named here, before the voxels are copied.
    if (!(m.voxelSize > 0.0) || !std::isfinite(m.voxelSize) || !isFinite(m.origin)) {
        std::ostringstream s;
        s << where << ": transform: voxel size " << m.voxelSize << ", first voxel at (" << m.origin.x << ", " << m.origin.y << ", "
          << m.origin.z << "); expected a finite voxel size > 0 and a finite position";
        throw FileError(s.str());
    }
    m.values.assign(m.voxelCount(), 0.0f);
    auto put = [&](const openvdb::Coord& c, float v) {
        if (!std::isfinite(v) || v < 0.0f) {
            std::ostringstream s;
            s << where << ": voxel " << coordText(c) << ": density " << v << "; expected a finite value >= 0";
            throw FileError(s.str());
        }
        const openvdb::Coord r = c - box.min();
        m.values[m.index({r.x(), r.y(), r.z()})] = v;
    };
    for (auto it = grid.cbeginValueOn(); it; ++it) {
        if (it.isVoxelValue()) {
            put(it.getCoord(), *it);
        } else {
            openvdb::CoordBBox tile;
            it.getBoundingBox(tile);
            for (auto c = tile.begin(); c; ++c) put(*c, *it);
        }
    }
    // Crop to the voxels of non-zero density: active zeros cost sweeps and hold nothing.
    glm::ivec3 lo(m.dims), hi(-1);
    for (int z = 0; z < m.dims.z; ++z)
        for (int y = 0; y < m.dims.y; ++y)
            for (int x = 0; x < m.dims.x; ++x)
                if (m.values[m.index({x, y, z})] > 0.0f) {
                    lo = glm::min(lo, glm::ivec3(x, y, z));
                    hi = glm::max(hi, glm::ivec3(x, y, z));
                }
    if (hi.x < 0) throw FileError(where + ": empty (every active voxel has density 0)");
    if (lo == glm::ivec3(0) && hi == m.dims - 1) return m;
    DenseGrid c = m;
    c.dims = hi - lo + 1;
    c.origin = m.origin + m.voxelSize * glm::dvec3(lo);
    c.values.assign(c.voxelCount(), 0.0f);
    for (int z = 0; z < c.dims.z; ++z)
        for (int y = 0; y < c.dims.y; ++y)
            for (int x = 0; x < c.dims.x; ++x) c.values[c.index({x, y, z})] = m.values[m.index(lo + glm::ivec3(x, y, z))];
    return c;
}

namespace {

DenseGrid readGrid(const std::string& name, const std::string& gridName, const std::string& gridOption, std::size_t maxVoxels) {
    // Through a stream that throws where a read fails: OpenVDB's own file reader, given a cut
    // file, leaves a length read past the end uninitialised and then allocates and clears that
    // many bytes (a cut 100-byte file took 0.1 s or, at random, 40-110 s and gigabytes).
    std::ifstream is(name, std::ios::binary);
    is.exceptions(std::ios::failbit | std::ios::badbit);
    openvdb::io::Stream stream(is, /*delayLoad=*/false);
    const openvdb::GridPtrVecPtr grids = stream.getGrids();
    openvdb::GridBase::Ptr base;
    std::string have;
    for (const openvdb::GridBase::Ptr& g : grids ? *grids : openvdb::GridPtrVec{}) {
        if (!base && g->getName() == gridName) base = g;
        have += (have.empty() ? "" : ", ") + ("'" + g->getName() + "' (" + g->valueType() + ")");
    }
    if (!base)
        throw FileError(name + ": no grid named '" + gridName + "'; the file has " + (have.empty() ? "no grids" : have) +
                        " (choose one by its name: " + gridOption + ")");
    const std::string where = name + ": grid '" + gridName + "'";
    const openvdb::FloatGrid::Ptr grid = openvdb::gridPtrCast<openvdb::FloatGrid>(base);
    if (!grid) throw FileError(where + ": values are " + base->valueType() + "; expected a float density grid");
    if (grid->activeVoxelCount() == 0) throw FileError(where + ": empty (no active voxels)");
    if (!grid->hasUniformVoxels()) {
        const openvdb::Vec3d v = grid->voxelSize();
        std::ostringstream s;
        s << where << ": non-uniform voxels (" << v.x() << " x " << v.y() << " x " << v.z() << "); expected cubic voxels";
        throw FileError(s.str());
    }
    const std::string mapType = grid->transform().baseMap()->type();
    const bool axisAligned = mapType == openvdb::math::UniformScaleMap::mapType() ||
                             mapType == openvdb::math::UniformScaleTranslateMap::mapType() ||
                             mapType == openvdb::math::TranslationMap::mapType() || mapType == openvdb::math::ScaleMap::mapType() ||
                             mapType == openvdb::math::ScaleTranslateMap::mapType();
    if (!grid->transform().isLinear() || !axisAligned)
        throw FileError(where + ": transform " + mapType + "; expected an axis-aligned uniform scale and translation");
    return denseFromGrid(*grid, where, maxVoxels);
}

} // namespace

DenseGrid readDenseFloatGrid(const std::filesystem::path& path, const std::string& gridName, const std::string& gridOption,
                             std::size_t maxVoxels) {
    openvdb::initialize(); // idempotent and thread-safe
    const std::string name = path.string();
    requireRegularFile(path, "an OpenVDB file");
    return guardLibraryRead(name, "OpenVDB file", [&] { return readGrid(name, gridName, gridOption, maxVoxels); });
}

} // namespace nimbus::vdb
