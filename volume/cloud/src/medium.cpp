#include <nimbus/cloud/medium.h>

#include <nimbus/vdb/dense_grid.h>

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

bool isFinite(const glm::dvec3& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

Medium fromDense(vdb::DenseGrid g) {
    Medium m;
    m.dims = g.dims;
    m.origin = g.origin;
    m.voxelSize = g.voxelSize;
    m.density = std::move(g.values);
    return m;
}

} // namespace

std::size_t Medium::activeCount() const {
    return std::size_t(std::count_if(density.begin(), density.end(), [](float d) { return d > 0.0f; }));
}

Medium loadMedium(const std::filesystem::path& path, const std::string& gridName) {
    return fromDense(vdb::readDenseFloatGrid(path, gridName, "loadMedium's gridName", kMaxMediumVoxels));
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
    Medium m = fromDense(vdb::denseFromGrid(*cloud, "procedural cloud", kMaxMediumVoxels));
    m.densityScale = 2.0; // σ_t up to 2/m: optical depth of order 10 across the core
    return m;
}

} // namespace nimbus::cloud
