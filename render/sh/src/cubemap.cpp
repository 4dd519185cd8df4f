#include <nimbus/sh/cubemap.h>

#include <nimbus/core/error.h>

#include <glm/geometric.hpp>

#include <cmath>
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
        throw InvalidArgument(std::string(who) + ": resolution: expected 1 to 32768, got " +
                              std::to_string(resolution));
}

void requireCube(const CubeMapView& cube, const char* who) {
    requireResolution(cube.resolution, who);
    const std::size_t r = std::size_t(cube.resolution);
    if (cube.rgb.size() != 6 * r * r * 3)
        throw InvalidArgument(std::string(who) + ": cube map: expected " +
                              std::to_string(6 * r * r * 3) + " floats, got " +
                              std::to_string(cube.rgb.size()));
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
    if (!(ma > 0.0)) throw InvalidArgument("sh::cubeCoord: direction: expected a non-zero vector");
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

CubeMapImage cubeFromCross(const RgbImageView& cross, CrossLayout layout) {
    requireValidImage(cross, "sh::cubeFromCross");
    const int cols = layout == CrossLayout::Horizontal ? 4 : 3;
    const int rows = layout == CrossLayout::Horizontal ? 3 : 4;
    if (cross.width % cols != 0 || cross.height % rows != 0 ||
        cross.width / cols != cross.height / rows)
        throw InvalidArgument(
            std::string("sh::cubeFromCross: image size: expected ") + std::to_string(cols) +
            "R x " + std::to_string(rows) + "R pixels for a " +
            (layout == CrossLayout::Horizontal ? "horizontal" : "vertical") + " cross, got " +
            std::to_string(cross.width) + "x" + std::to_string(cross.height));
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

CubeMapImage cubeFromLatLong(const RgbImageView& latLong, int resolution, int superSamples) {
    requireValidImage(latLong, "sh::cubeFromLatLong");
    requireResolution(resolution, "sh::cubeFromLatLong");
    if (superSamples < 1)
        throw InvalidArgument("sh::cubeFromLatLong: superSamples: expected >= 1, got " +
                              std::to_string(superSamples));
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
                        sum += w * latLongLookup(latLong, cubeTexelDirection(CubeFace(f), fi, fj, fine));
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

RadianceSH projectCubeMapReference(int order, const CubeMapView& cube) {
    requireOrder(order, 1 << 12, "sh::projectCubeMapReference");
    requireCube(cube, "sh::projectCubeMapReference");
    const int r = cube.resolution;
    RadianceSH out(order);
    std::vector<double> y(std::size_t(coefficientCount(order)));
    for (int f = 0; f < kCubeFaceCount; ++f)
        for (int j = 0; j < r; ++j)
            for (int i = 0; i < r; ++i) {
                evalBasis(order, cubeTexelDirection(CubeFace(f), i, j, r), y);
                const double w = cubeTexelSolidAngle(i, j, r);
                const std::size_t k = ((std::size_t(f) * r + j) * r + i) * 3;
                const glm::dvec3 l(cube.rgb[k], cube.rgb[k + 1], cube.rgb[k + 2]);
                for (std::size_t c = 0; c < y.size(); ++c) out[c] += (w * y[c]) * l;
            }
    return out;
}

// Note [Projection table]
// Projection is c_i = Σ_t W_t,i L_t with W_t,i = Y_i(ω_t) Ω_t: a (6R²) × n² matrix applied to
// the RGB texels. W is stored texel-major with each row padded to a multiple of 8 floats, so
// the inner loop over coefficients is a straight multiply-add of contiguous arrays that the
// compiler vectorises without reassociating any sum (no -ffast-math). Accumulation is in
// float over one row of R texels at a time, then in double across rows, so the rounding
// error is that of an R-term float sum (below 1e-5 relative for R ≤ 64:
// tests/sh/cubemap_test.cpp, kTableVsReference), far under the discretisation error of the
// cube map itself, and the result is the same whatever the thread count of the caller.
CubeProjection::CubeProjection(int order, int resolution) : mOrder(order), mResolution(resolution) {
    requireOrder(order, 1 << 12, "sh::CubeProjection");
    requireResolution(resolution, "sh::CubeProjection");
    const std::size_t n = std::size_t(coefficientCount(order));
    mStride = (n + 7) / 8 * 8;
    const std::size_t texels = std::size_t(6) * resolution * resolution;
    mWeights.assign(texels * mStride, 0.0f);
    std::vector<double> y(n);
    for (int f = 0; f < kCubeFaceCount; ++f)
        for (int j = 0; j < resolution; ++j)
            for (int i = 0; i < resolution; ++i) {
                evalBasis(order, cubeTexelDirection(CubeFace(f), i, j, resolution), y);
                const double w = cubeTexelSolidAngle(i, j, resolution);
                const std::size_t t = (std::size_t(f) * resolution + j) * resolution + i;
                for (std::size_t c = 0; c < n; ++c) mWeights[t * mStride + c] = float(w * y[c]);
            }
}

void CubeProjection::project(const CubeMapView& cube, RadianceSH& out) const {
    requireCube(cube, "sh::CubeProjection::project");
    if (cube.resolution != mResolution)
        throw InvalidArgument("sh::CubeProjection::project: cube map resolution: expected " +
                              std::to_string(mResolution) + ", got " +
                              std::to_string(cube.resolution));
    if (out.order() != mOrder) out = RadianceSH(mOrder);
    const std::size_t stride = mStride;
    // Float accumulators for one row of R texels, flushed into double sums after each row, so
    // float rounding grows with R rather than with 6R² (Note [Projection table]).
    float accStack[3 * 256];
    std::vector<float> accHeap;
    float* acc = accStack;
    if (stride > 256) {
        accHeap.resize(3 * stride);
        acc = accHeap.data();
    }
    float* __restrict accR = acc;
    float* __restrict accG = acc + stride;
    float* __restrict accB = acc + 2 * stride;
    std::vector<double> total(3 * stride, 0.0);
    const std::size_t r = std::size_t(mResolution);
    const std::size_t rows = 6 * r;
    const float* __restrict rgb = cube.rgb.data();
    const float* __restrict w = mWeights.data();
    for (std::size_t row = 0; row < rows; ++row) {
        for (std::size_t k = 0; k < 3 * stride; ++k) acc[k] = 0.0f;
        for (std::size_t t = row * r; t < (row + 1) * r; ++t) {
            const float red = rgb[3 * t], green = rgb[3 * t + 1], blue = rgb[3 * t + 2];
            const float* __restrict wt = w + t * stride;
            for (std::size_t c = 0; c < stride; ++c) {
                accR[c] += wt[c] * red;
                accG[c] += wt[c] * green;
                accB[c] += wt[c] * blue;
            }
        }
        for (std::size_t k = 0; k < 3 * stride; ++k) total[k] += double(acc[k]);
    }
    for (std::size_t c = 0; c < out.size(); ++c)
        out[c] = glm::dvec3(total[c], total[stride + c], total[2 * stride + c]);
}

RadianceSH CubeProjection::project(const CubeMapView& cube) const {
    RadianceSH out(mOrder);
    project(cube, out);
    return out;
}

} // namespace nimbus::sh
