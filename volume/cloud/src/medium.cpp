#include <nimbus/cloud/medium.h>

#include <nimbus/core/binary_io.h>
#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/core/library_error.h>
#include <nimbus/core/random.h>

#include <tbb/parallel_for.h>

#include <openvdb/io/Stream.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/LevelSetUtil.h>

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/vector_relational.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace nimbus::cloud {

namespace {

std::string coordText(const openvdb::Coord& c) {
    return "(" + std::to_string(c.x()) + ", " + std::to_string(c.y()) + ", " + std::to_string(c.z()) + ")";
}

bool isFinite(const glm::dvec3& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

// Dense copy of a float grid's active values over their bounding box.
Medium denseFromGrid(const openvdb::FloatGrid& grid, const std::string& where) {
    const openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    Medium m;
    // The dense box spans every active voxel and tile: far-apart voxels or one huge tile
    // would ask for more memory than exists. Counted in double before anything is allocated.
    const double span[3] = {double(box.max().x()) - double(box.min().x()) + 1.0, double(box.max().y()) - double(box.min().y()) + 1.0,
                            double(box.max().z()) - double(box.min().z()) + 1.0};
    if (!(span[0] * span[1] * span[2] <= double(kMaxMediumVoxels)) || !(span[0] <= 65536 && span[1] <= 65536 && span[2] <= 65536))
        throw FileError(where + ": active voxels span " + formatNumber(span[0]) + " x " + formatNumber(span[1]) + " x " + formatNumber(span[2]) +
                        " voxels; expected a dense box of at most " + std::to_string(kMaxMediumVoxels) + " voxels and 65536 per axis");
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
    m.density.assign(m.voxelCount(), 0.0f);
    auto put = [&](const openvdb::Coord& c, float v) {
        if (!std::isfinite(v) || v < 0.0f) {
            std::ostringstream s;
            s << where << ": voxel " << coordText(c) << ": density " << v << "; expected a finite value >= 0";
            throw FileError(s.str());
        }
        const openvdb::Coord r = c - box.min();
        m.density[m.index({r.x(), r.y(), r.z()})] = v;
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
                if (m.density[m.index({x, y, z})] > 0.0f) {
                    lo = glm::min(lo, glm::ivec3(x, y, z));
                    hi = glm::max(hi, glm::ivec3(x, y, z));
                }
    if (hi.x < 0) throw FileError(where + ": empty (every active voxel has density 0)");
    if (lo == glm::ivec3(0) && hi == m.dims - 1) return m;
    Medium c = m;
    c.dims = hi - lo + 1;
    c.origin = m.position(lo);
    c.density.assign(c.voxelCount(), 0.0f);
    for (int z = 0; z < c.dims.z; ++z)
        for (int y = 0; y < c.dims.y; ++y)
            for (int x = 0; x < c.dims.x; ++x) c.density[c.index({x, y, z})] = m.density[m.index(lo + glm::ivec3(x, y, z))];
    return c;
}

} // namespace

std::size_t Medium::activeCount() const {
    return std::size_t(std::count_if(density.begin(), density.end(), [](float d) { return d > 0.0f; }));
}

namespace {

Medium readMedium(const std::string& name, const std::string& gridName) {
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
                        " (choose one by its name: loadMedium's gridName)");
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
    return denseFromGrid(*grid, where);
}

} // namespace

Medium loadMedium(const std::filesystem::path& path, const std::string& gridName) {
    openvdb::initialize(); // idempotent and thread-safe
    const std::string name = path.string();
    requireRegularFile(path, "an OpenVDB file");
    return guardLibraryRead(name, "OpenVDB file", [&] { return readMedium(name, gridName); });
}

void validate(const Medium& m, const std::string& what) {
    if (glm::any(glm::lessThan(m.dims, glm::ivec3(1)))) throw InvalidArgument(what + ": dims: expected ≥ 1 voxel per axis");
    if (m.density.size() != m.voxelCount())
        throw InvalidArgument(what + ": density: expected " + std::to_string(m.voxelCount()) + " values, got " + std::to_string(m.density.size()));
    if (!(m.voxelSize > 0.0) || !std::isfinite(m.voxelSize)) throw InvalidArgument(what + ": voxel size: expected a finite value > 0");
    if (!isFinite(m.origin)) throw InvalidArgument(what + ": origin: expected a finite position");
    if (!(m.densityScale >= 0.0) || !std::isfinite(m.densityScale))
        throw InvalidArgument(what + ": density scale: expected a finite value >= 0");
    if (!(m.albedo >= 0.0 && m.albedo <= 1.0)) throw InvalidArgument(what + ": albedo: expected a value in [0, 1]");
    if (!(m.g > -1.0 && m.g < 1.0)) throw InvalidArgument(what + ": g: expected a value in (-1, 1)");
    for (std::size_t i = 0; i < m.density.size(); ++i)
        if (!std::isfinite(m.density[i]) || m.density[i] < 0.0f)
            throw InvalidArgument(what + ": density[" + std::to_string(i) + "]: expected a finite value >= 0");
}

double maxVoxelOpticalDepth(const Medium& m) {
    float maxDensity = 0.0f;
    for (float d : m.density) maxDensity = std::max(maxDensity, d);
    return m.extinction(maxDensity) * m.voxelSize;
}

Medium refineMedium(const Medium& m, int factor) {
    validate(m, "refineMedium: medium");
    if (factor < 1 || factor > 15 || factor % 2 == 0)
        throw InvalidArgument("refineMedium: factor: expected an odd factor 1 to 15, got " + std::to_string(factor));
    if (factor == 1) return m;
    const double fine = double(m.voxelCount()) * double(factor) * double(factor) * double(factor);
    if (!(fine <= double(kMaxMediumVoxels)))
        throw InvalidArgument("refineMedium: " + std::to_string(factor) + "x finer would be " + formatNumber(fine) +
                              " voxels; expected at most " + std::to_string(kMaxMediumVoxels));
    Medium f = m;
    f.dims = m.dims * factor;
    f.voxelSize = m.voxelSize / factor;
    f.origin = m.origin - 0.5 * m.voxelSize + 0.5 * f.voxelSize;
    f.density.assign(f.voxelCount(), 0.0f);
    // Trilinear weights along one axis: fine index i samples coarse cells lo[i], lo[i] + 1. An
    // odd factor puts a fine centre on every coarse centre, where the trilinear medium has its
    // kinks, so that the fine grid's trilinear medium is the coarse one exactly (inside the
    // outermost centres).
    auto axis = [&](int a, std::vector<int>& lo, std::vector<float>& t) {
        const int n = f.dims[a];
        lo.resize(std::size_t(n));
        t.resize(std::size_t(n));
        for (int i = 0; i < n; ++i) {
            const double g = (double(i) + 0.5) / factor - 0.5; // coarse index coordinate of the fine centre
            const int b = int(std::floor(g));
            lo[std::size_t(i)] = b;
            t[std::size_t(i)] = float(g - b);
        }
    };
    std::vector<int> lx, ly, lz;
    std::vector<float> tx, ty, tz;
    axis(0, lx, tx);
    axis(1, ly, ty);
    axis(2, lz, tz);
    auto at = [&](int x, int y, int z) {
        return x < 0 || y < 0 || z < 0 || x >= m.dims.x || y >= m.dims.y || z >= m.dims.z ? 0.0f : m.density[m.index({x, y, z})];
    };
    tbb::parallel_for(0, f.dims.z, [&](int k) {
        for (int j = 0; j < f.dims.y; ++j)
            for (int i = 0; i < f.dims.x; ++i) {
                const int x = lx[std::size_t(i)], y = ly[std::size_t(j)], z = lz[std::size_t(k)];
                const float u = tx[std::size_t(i)], v = ty[std::size_t(j)], w = tz[std::size_t(k)];
                float d = 0.0f;
                for (int c = 0; c < 8; ++c) {
                    const float wc = ((c & 1) ? u : 1.0f - u) * ((c & 2) ? v : 1.0f - v) * ((c & 4) ? w : 1.0f - w);
                    if (wc != 0.0f) d += wc * at(x + (c & 1), y + ((c >> 1) & 1), z + (c >> 2));
                }
                f.density[f.index({i, j, k})] = d;
            }
    });
    return f;
}

Medium effectiveMedium(const Medium& m) {
    Medium out = m;
    const double ag = m.albedo * m.g;
    out.densityScale = m.densityScale * (1.0 - ag);
    out.albedo = 1.0 - ag > 0.0 ? m.albedo * (1.0 - m.g) / (1.0 - ag) : 0.0;
    out.g = 0.0;
    return out;
}

Medium homogeneousSphere(int resolution, double radius, double sigma, double albedo) {
    Medium m;
    m.dims = glm::ivec3(resolution);
    m.voxelSize = 2.2 * radius / resolution;
    m.origin = glm::dvec3(-1.1 * radius + 0.5 * m.voxelSize);
    m.densityScale = sigma;
    m.albedo = albedo;
    m.density.assign(m.voxelCount(), 0.0f);
    constexpr int kSub = 8;
    for (int z = 0; z < resolution; ++z)
        for (int y = 0; y < resolution; ++y)
            for (int x = 0; x < resolution; ++x) {
                const glm::dvec3 c = m.position({x, y, z});
                const double r = glm::length(c), half = 0.5 * std::sqrt(3.0) * m.voxelSize;
                float cover = 0.0f;
                if (r + half <= radius) {
                    cover = 1.0f;
                } else if (r - half < radius) {
                    int inside = 0;
                    for (int k = 0; k < kSub * kSub * kSub; ++k) {
                        const glm::dvec3 s = c + m.voxelSize * (glm::dvec3(k % kSub, (k / kSub) % kSub, k / (kSub * kSub)) + 0.5) / double(kSub) -
                                             0.5 * m.voxelSize;
                        inside += glm::length(s) < radius;
                    }
                    cover = float(inside) / float(kSub * kSub * kSub);
                }
                m.density[m.index({x, y, z})] = cover;
            }
    return m;
}

namespace {

// Value noise on the integer lattice (hashed), smoothly interpolated; fractal sum of octaves.
double valueNoise(const glm::dvec3& p, std::uint64_t seed) {
    const glm::dvec3 f = glm::floor(p);
    const glm::dvec3 t = p - f;
    const glm::dvec3 s = t * t * (3.0 - 2.0 * t);
    auto hash = [&](int x, int y, int z) {
        std::uint64_t h = seed ^ (std::uint64_t(std::uint32_t(x)) * 0x9E3779B97F4A7C15ull) ^
                          (std::uint64_t(std::uint32_t(y)) * 0xC2B2AE3D27D4EB4Full) ^ (std::uint64_t(std::uint32_t(z)) * 0x165667B19E3779F9ull);
        return double(SplitMix64(h).next() >> 11) * 0x1.0p-53;
    };
    const int x0 = int(f.x), y0 = int(f.y), z0 = int(f.z);
    double v = 0.0;
    for (int c = 0; c < 8; ++c) {
        const int dx = c & 1, dy = (c >> 1) & 1, dz = c >> 2;
        const double w = (dx ? s.x : 1 - s.x) * (dy ? s.y : 1 - s.y) * (dz ? s.z : 1 - s.z);
        v += w * hash(x0 + dx, y0 + dy, z0 + dz);
    }
    return v;
}

double fbm(const glm::dvec3& p, std::uint64_t seed) {
    double sum = 0.0, amp = 0.5, freq = 1.0;
    for (int o = 0; o < 5; ++o, amp *= 0.5, freq *= 2.03) sum += amp * valueNoise(p * freq, seed + std::uint64_t(o));
    return sum; // in [0, ~1)
}

} // namespace

Medium proceduralCloud(const ProceduralOptions& o) {
    if (o.resolution < 8 || o.resolution > 1024) throw InvalidArgument("proceduralCloud: resolution: expected 8 to 1024");
    openvdb::initialize(); // idempotent and thread-safe
    const double voxel = o.size / o.resolution;
    const float halfWidth = 3.0f;
    // A cumulus: a wide base of spheres and a few towers on it, as a level set.
    SplitMix64 rng(streamSeed(o.seed, 0xc10d));
    openvdb::FloatGrid::Ptr cloud;
    const double R = 0.5 * o.size;
    for (int i = 0; i < 9; ++i) {
        const double a = 2 * 3.14159265358979 * rng.uniform();
        const double d = (i == 0 ? 0.0 : 0.45 + 0.2 * rng.uniform()) * R;
        const double r = (i == 0 ? 0.42 : 0.22 + 0.12 * rng.uniform()) * R;
        const double h = (i < 5 ? -0.1 : 0.05 + 0.15 * rng.uniform()) * R;
        const openvdb::Vec3f centre(float(d * std::cos(a) * 0.9), float(h), float(d * std::sin(a) * 0.55));
        openvdb::FloatGrid::Ptr s = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(float(r), centre, float(voxel), halfWidth);
        if (!cloud) cloud = s;
        else openvdb::tools::csgUnion(*cloud, *s);
    }
    // Level set → fog volume (0 outside, rising to 1 a few voxels inside), then eroded by
    // fractal noise so the edges are wispy.
    openvdb::tools::sdfToFogVolume(*cloud);
    for (auto it = cloud->beginValueOn(); it; ++it) {
        const openvdb::Vec3d w = cloud->indexToWorld(it.getCoord());
        const double n = fbm(glm::dvec3(w.x(), w.y(), w.z()) * (4.0 / o.size), o.seed);
        const double v = std::clamp(double(*it) * 1.6 * n - 0.15, 0.0, 1.0);
        it.setValue(float(v));
    }
    Medium m = denseFromGrid(*cloud, "procedural cloud");
    m.densityScale = 2.0; // σ_t up to 2/m: optical depth of order 10 across the core
    return m;
}

} // namespace nimbus::cloud
