#include <nimbus/sh/cubemap.h>

#include <nimbus/core/error.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <numbers>
#include <string>

namespace nimbus::sh {

namespace {
const CubeFaceFrame kFrames[kCubeFaceCount] = {
    {{+1, 0, 0}, {0, +1, 0}, {0, 0, +1}}, // PosX
    {{-1, 0, 0}, {0, +1, 0}, {0, 0, -1}}, // NegX
    {{0, +1, 0}, {0, 0, +1}, {+1, 0, 0}}, // PosY
    {{0, -1, 0}, {0, 0, -1}, {+1, 0, 0}}, // NegY
    {{0, 0, +1}, {0, +1, 0}, {-1, 0, 0}}, // PosZ
    {{0, 0, -1}, {0, +1, 0}, {+1, 0, 0}}, // NegZ
};

void requireResolution(int resolution, const char* who) {
    if (resolution < 1 || resolution > (1 << 15))
        NIMBUS_THROW(InvalidArgument(std::string(who) + ": resolution: expected 1 to 32768, got " +
                                     std::to_string(resolution)));
}

void requireCube(const CubeMapView& cube, const char* who) {
    requireResolution(cube.resolution, who);
    const std::size_t r = std::size_t(cube.resolution);
    if (cube.rgb.size() != 6 * r * r * 3)
        NIMBUS_THROW(InvalidArgument(std::string(who) + ": cube map: expected " +
                                     std::to_string(6 * r * r * 3) + " floats, got " +
                                     std::to_string(cube.rgb.size())));
}

// Cell (column, row) of each face in a cross, and whether it is stored rotated by 180°.
struct CrossCell {
    int col, row;
    bool rotated;
};
CrossCell crossCell(CubeFace f, CrossLayout layout) {
    if (layout == CrossLayout::Horizontal) {
        switch (f) {
        case CubeFace::NegX: return {0, 1, false};
        case CubeFace::NegZ: return {1, 1, false};
        case CubeFace::PosX: return {2, 1, false};
        case CubeFace::PosZ: return {3, 1, false};
        case CubeFace::PosY: return {1, 0, false};
        case CubeFace::NegY: return {1, 2, false};
        }
    } else {
        switch (f) {
        case CubeFace::NegX: return {0, 1, false};
        case CubeFace::NegZ: return {1, 1, false};
        case CubeFace::PosX: return {2, 1, false};
        case CubeFace::PosY: return {1, 0, false};
        case CubeFace::NegY: return {1, 2, false};
        case CubeFace::PosZ: return {1, 3, true};
        }
    }
    return {0, 0, false};
}
} // namespace

const CubeFaceFrame& cubeFaceFrame(CubeFace face) { return kFrames[int(face)]; }

glm::dvec3 cubeDirection(CubeFace face, double s, double t) {
    const CubeFaceFrame& f = kFrames[int(face)];
    return glm::normalize(f.forward + (2.0 * s - 1.0) * f.right + (1.0 - 2.0 * t) * f.up);
}

glm::dvec3 cubeTexelDirection(CubeFace face, int i, int j, int resolution) {
    return cubeDirection(face, (i + 0.5) / resolution, (j + 0.5) / resolution);
}

CubeCoord cubeCoord(const glm::dvec3& d) {
    const double ax = std::abs(d.x), ay = std::abs(d.y), az = std::abs(d.z);
    CubeFace face;
    double ma;
    if (ax >= ay && ax >= az) {
        face = d.x >= 0 ? CubeFace::PosX : CubeFace::NegX;
        ma = ax;
    } else if (ay >= az) {
        face = d.y >= 0 ? CubeFace::PosY : CubeFace::NegY;
        ma = ay;
    } else {
        face = d.z >= 0 ? CubeFace::PosZ : CubeFace::NegZ;
        ma = az;
    }
    if (!(ma > 0.0)) NIMBUS_THROW(InvalidArgument("sh::cubeCoord: direction: expected a non-zero vector"));
    const CubeFaceFrame& f = kFrames[int(face)];
    const double a = glm::dot(d, f.right) / ma; // 2s − 1
    const double b = glm::dot(d, f.up) / ma;    // 1 − 2t
    return {face, 0.5 * (a + 1.0), 0.5 * (1.0 - b)};
}

// Note [Texel solid angle]
// On the face plane at distance 1 the solid angle of the rectangle [0,x]×[0,y] is
// A(x, y) = atan2(x·y, √(x² + y² + 1)); a texel spanning [x0,x1]×[y0,y1] therefore subtends
// A(x0,y0) − A(x0,y1) − A(x1,y0) + A(x1,y1) exactly. The six faces' texels sum to 4π.
double cubeTexelSolidAngle(int i, int j, int resolution) {
    auto area = [](double x, double y) { return std::atan2(x * y, std::sqrt(x * x + y * y + 1.0)); };
    const double x0 = 2.0 * i / resolution - 1.0, x1 = 2.0 * (i + 1) / resolution - 1.0;
    const double y0 = 2.0 * j / resolution - 1.0, y1 = 2.0 * (j + 1) / resolution - 1.0;
    return area(x0, y0) - area(x0, y1) - area(x1, y0) + area(x1, y1);
}

// Note [Constant-preserving weights]
// The projection weight of texel t for coefficient i is the midpoint rule Y_i(ω_t) Ω_t with
// its sphere-wide error removed: W_t,i = Ω_t (Y_i(ω_t) − ε_i / 4π), ε_i = Σ_t Y_i(ω_t) Ω_t for
// i > 0 (the rule's error in integrating Y_i itself, which is exactly 0). Then a constant
// map projects to exactly its DC term at every order (Σ_t W_t,i = 0 for i > 0; the plain
// midpoint rule leaves ~1% in band 4, the cube's first invariant band), while smooth maps keep
// the midpoint rule's O(h²)-in-the-mean accuracy. (Integrating Y_i exactly over each texel
// also preserves constants, but is measurably worse on real environments: it projects the
// box-filtered map exactly instead of the underlying radiance approximately.)
void constantPreservingWeights(CubeFace face, int i, int j, int resolution, int order,
                               std::span<const double> error, std::span<double> out) {
    evalBasis(order, cubeTexelDirection(face, i, j, resolution), out);
    const double omega = cubeTexelSolidAngle(i, j, resolution);
    out[0] *= omega;
    for (std::size_t c = 1; c < std::size_t(coefficientCount(order)); ++c)
        out[c] = omega * (out[c] - error[c] / (4.0 * std::numbers::pi));
}

// ε_i of Note [Constant-preserving weights].
std::vector<double> midpointError(int resolution, int order) {
    const std::size_t n = std::size_t(coefficientCount(order));
    std::vector<double> eps(n, 0.0), y(n);
    for (int f = 0; f < kCubeFaceCount; ++f)
        for (int j = 0; j < resolution; ++j)
            for (int i = 0; i < resolution; ++i) {
                evalBasis(order, cubeTexelDirection(CubeFace(f), i, j, resolution), y);
                const double omega = cubeTexelSolidAngle(i, j, resolution);
                for (std::size_t c = 1; c < n; ++c) eps[c] += omega * y[c];
            }
    return eps;
}

CubeMapImage cubeFromCross(const RgbImageView& cross, CrossLayout layout) {
    requireValidImage(cross, "sh::cubeFromCross");
    const int cols = layout == CrossLayout::Horizontal ? 4 : 3;
    const int rows = layout == CrossLayout::Horizontal ? 3 : 4;
    if (cross.width % cols != 0 || cross.height % rows != 0 ||
        cross.width / cols != cross.height / rows)
        NIMBUS_THROW(InvalidArgument(
                   std::string("sh::cubeFromCross: image size: expected ") + std::to_string(cols) +
                   "R x " + std::to_string(rows) + "R pixels for a " +
                   (layout == CrossLayout::Horizontal ? "horizontal" : "vertical") + " cross, got " +
                   std::to_string(cross.width) + "x" + std::to_string(cross.height)));
    const int r = cross.width / cols;
    CubeMapImage cube{r, std::vector<float>(std::size_t(6) * r * r * 3)};
    for (int f = 0; f < kCubeFaceCount; ++f) {
        const CrossCell cell = crossCell(CubeFace(f), layout);
        for (int j = 0; j < r; ++j)
            for (int i = 0; i < r; ++i) {
                const int ci = cell.rotated ? r - 1 - i : i;
                const int cj = cell.rotated ? r - 1 - j : j;
                const glm::dvec3 v = cross.pixel(cell.col * r + ci, cell.row * r + cj);
                float* t = cube.texel(CubeFace(f), i, j);
                t[0] = float(v.x);
                t[1] = float(v.y);
                t[2] = float(v.z);
            }
    }
    return cube;
}

std::vector<float> crossFromCube(const CubeMapView& cube, CrossLayout layout, int& width,
                                 int& height) {
    requireCube(cube, "sh::crossFromCube");
    const int r = cube.resolution;
    width = r * (layout == CrossLayout::Horizontal ? 4 : 3);
    height = r * (layout == CrossLayout::Horizontal ? 3 : 4);
    std::vector<float> out(std::size_t(width) * std::size_t(height) * 3, 0.0f);
    for (int f = 0; f < kCubeFaceCount; ++f) {
        const CrossCell cell = crossCell(CubeFace(f), layout);
        for (int j = 0; j < r; ++j)
            for (int i = 0; i < r; ++i) {
                const int ci = cell.rotated ? r - 1 - i : i;
                const int cj = cell.rotated ? r - 1 - j : j;
                const std::size_t src = ((std::size_t(f) * r + j) * r + i) * 3;
                const std::size_t dst =
                    (std::size_t(cell.row * r + cj) * std::size_t(width) + std::size_t(cell.col * r + ci)) * 3;
                for (int c = 0; c < 3; ++c) out[dst + c] = cube.rgb[src + c];
            }
    }
    return out;
}

CubeMapImage cubeFromFunction(int resolution, int superSamples, const std::function<glm::dvec3(const glm::dvec3&)>& radiance) {
    requireResolution(resolution, "sh::cubeFromFunction");
    if (superSamples < 1)
        NIMBUS_THROW(InvalidArgument("sh::cubeFromFunction: superSamples: expected >= 1, got " + std::to_string(superSamples)));
    const int r = resolution;
    const int fine = r * superSamples;
    CubeMapImage cube{r, std::vector<float>(std::size_t(6) * r * r * 3)};
    for (int f = 0; f < kCubeFaceCount; ++f)
        for (int j = 0; j < r; ++j)
            for (int i = 0; i < r; ++i) {
                glm::dvec3 sum(0.0);
                double wsum = 0.0;
                for (int sj = 0; sj < superSamples; ++sj)
                    for (int si = 0; si < superSamples; ++si) {
                        const int fi = i * superSamples + si, fj = j * superSamples + sj;
                        const double w = cubeTexelSolidAngle(fi, fj, fine);
                        sum += w * radiance(cubeTexelDirection(CubeFace(f), fi, fj, fine));
                        wsum += w;
                    }
                const glm::dvec3 v = sum / wsum;
                float* t = cube.texel(CubeFace(f), i, j);
                t[0] = float(v.x);
                t[1] = float(v.y);
                t[2] = float(v.z);
            }
    return cube;
}

CubeMapImage cubeFromLatLong(const RgbImageView& latLong, int resolution, int superSamples) {
    requireValidImage(latLong, "sh::cubeFromLatLong");
    requireResolution(resolution, "sh::cubeFromLatLong");
    if (superSamples < 1)
        NIMBUS_THROW(InvalidArgument("sh::cubeFromLatLong: superSamples: expected >= 1, got " +
                                     std::to_string(superSamples)));
    return cubeFromFunction(resolution, superSamples, [&](const glm::dvec3& d) { return latLongLookup(latLong, d); });
}

RadianceSH projectCubeMapReference(int order, const CubeMapView& cube) {
    requireOrder(order, kMaxShOrder, "sh::projectCubeMapReference");
    requireCube(cube, "sh::projectCubeMapReference");
    const int r = cube.resolution;
    RadianceSH out(order);
    std::vector<double> w(std::size_t(coefficientCount(order)));
    const std::vector<double> eps = midpointError(r, order);
    for (int f = 0; f < kCubeFaceCount; ++f)
        for (int j = 0; j < r; ++j)
            for (int i = 0; i < r; ++i) {
                constantPreservingWeights(CubeFace(f), i, j, r, order, eps, w);
                const std::size_t k = ((std::size_t(f) * std::size_t(r) + std::size_t(j)) * std::size_t(r) + std::size_t(i)) * 3;
                const glm::dvec3 l(cube.rgb[k], cube.rgb[k + 1], cube.rgb[k + 2]);
                for (std::size_t c = 0; c < w.size(); ++c) out[c] += w[c] * l;
            }
    return out;
}

// Note [Projection table]
// Projection is c_i = Σ_t W_i,t L_t with W_i,t the weights of Note [Constant-preserving
// weights]: an n² × (6R²) matrix applied to
// the RGB texels. W is stored coefficient-major (one contiguous row of 6R² floats per
// coefficient) and the texels are de-interleaved into planar R, G, B, so each coefficient is
// three dot products over contiguous arrays. The dot products keep eight explicit partial
// sums (lane j takes texels t ≡ j mod 8, a GCC vector of eight floats) that are combined in a
// fixed order, in double, every kBlock texels. Nothing is reassociated behind our back (no
// -ffast-math), so the result is bit-identical for the SSE2 and AVX2 clones of the kernel
// and for any caller thread count. Float rounding is that of ≤ kBlock/8-term sums, below
// 1e-5 relative (tests/sh/cubemap_test.cpp, kTableVsReference), far under the discretisation
// error of the cube map itself.
namespace {
constexpr std::size_t kLanes = 8;
constexpr std::size_t kBlock = 2048;

// Dot products of one weight row with the planar R, G, B texels. Built twice, for AVX2 and for
// baseline x86-64, and picked at load time; both clones do the same operations in the same
// order, so they agree bit for bit.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
void dot3(const float* __restrict w, const float* __restrict r, const float* __restrict g,
          const float* __restrict b, std::size_t count, double out[3]) {
    // Eight float lanes as a GCC vector: one AVX register, or two SSE registers; lane j
    // always sums the same texels in the same order.
    typedef float Lanes __attribute__((vector_size(kLanes * sizeof(float))));
    double sr = 0.0, sg = 0.0, sb = 0.0;
    for (std::size_t start = 0; start < count; start += kBlock) {
        const std::size_t end = std::min(count, start + kBlock);
        Lanes ar = {}, ag = {}, ab = {};
        std::size_t t = start;
        for (; t + kLanes <= end; t += kLanes) {
            Lanes wv, rv, gv, bv; // unaligned loads
            std::memcpy(&wv, w + t, sizeof wv);
            std::memcpy(&rv, r + t, sizeof rv);
            std::memcpy(&gv, g + t, sizeof gv);
            std::memcpy(&bv, b + t, sizeof bv);
            ar += wv * rv;
            ag += wv * gv;
            ab += wv * bv;
        }
        for (std::size_t j = 0; t < end; ++t, ++j) {
            ar[j] += w[t] * r[t];
            ag[j] += w[t] * g[t];
            ab[j] += w[t] * b[t];
        }
        for (std::size_t j = 0; j < kLanes; ++j) {
            sr += double(ar[j]);
            sg += double(ag[j]);
            sb += double(ab[j]);
        }
    }
    out[0] = sr;
    out[1] = sg;
    out[2] = sb;
}
} // namespace

CubeProjection::CubeProjection(int order, int resolution) : mOrder(order), mResolution(resolution) {
    requireOrder(order, kMaxShOrder, "sh::CubeProjection");
    requireResolution(resolution, "sh::CubeProjection");
    const std::size_t n = std::size_t(coefficientCount(order));
    mTexels = std::size_t(6) * std::size_t(resolution) * std::size_t(resolution);
    mWeights.assign(n * mTexels, 0.0f);
    std::vector<double> w(n);
    const std::vector<double> eps = midpointError(resolution, order);
    for (int f = 0; f < kCubeFaceCount; ++f)
        for (int j = 0; j < resolution; ++j)
            for (int i = 0; i < resolution; ++i) {
                constantPreservingWeights(CubeFace(f), i, j, resolution, order, eps, w);
                const std::size_t t = (std::size_t(f) * std::size_t(resolution) + std::size_t(j)) * std::size_t(resolution) + std::size_t(i);
                for (std::size_t c = 0; c < n; ++c) mWeights[c * mTexels + t] = float(w[c]);
            }
}

void CubeProjection::projectPlanar(std::span<const float> red, std::span<const float> green,
                                   std::span<const float> blue, RadianceSH& out) const {
    if (red.size() != mTexels || green.size() != mTexels || blue.size() != mTexels)
        NIMBUS_THROW(InvalidArgument("sh::CubeProjection::projectPlanar: channels: expected " + std::to_string(mTexels) +
                                     " texels each, got " + std::to_string(red.size()) + ", " + std::to_string(green.size()) +
                                     ", " + std::to_string(blue.size())));
    if (out.order() != mOrder) out = RadianceSH(mOrder);
    double sum[3];
    for (std::size_t c = 0; c < out.size(); ++c) {
        dot3(mWeights.data() + c * mTexels, red.data(), green.data(), blue.data(), mTexels, sum);
        out[c] = glm::dvec3(sum[0], sum[1], sum[2]);
    }
}

void CubeProjection::project(const CubeMapView& cube, RadianceSH& out) const {
    requireCube(cube, "sh::CubeProjection::project");
    if (cube.resolution != mResolution)
        NIMBUS_THROW(InvalidArgument("sh::CubeProjection::project: cube map resolution: expected " +
                                     std::to_string(mResolution) + ", got " + std::to_string(cube.resolution)));
    // De-interleave into per-thread scratch (project() may run on many threads at once).
    thread_local std::vector<float> planar;
    planar.resize(3 * mTexels);
    float* r = planar.data();
    float* g = r + mTexels;
    float* b = g + mTexels;
    for (std::size_t t = 0; t < mTexels; ++t) {
        r[t] = cube.rgb[3 * t];
        g[t] = cube.rgb[3 * t + 1];
        b[t] = cube.rgb[3 * t + 2];
    }
    projectPlanar({r, mTexels}, {g, mTexels}, {b, mTexels}, out);
}

RadianceSH CubeProjection::project(const CubeMapView& cube) const {
    RadianceSH out(mOrder);
    project(cube, out);
    return out;
}

} // namespace nimbus::sh
