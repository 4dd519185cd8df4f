#include <nimbus/cloud/render.h>

#include <nimbus/core/error.h>
#include <nimbus/core/frame.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/rotation.h>

#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>

namespace nimbus::cloud {

namespace {

// Trilinear lookup of `channels` values per voxel (zero outside the box).
void sampleTrilinear(const Medium& m, const std::vector<float>& grid, int channels, const glm::dvec3& p, float* out) {
    const glm::dvec3 g = (p - m.origin) / m.voxelSize;
    const glm::ivec3 b(glm::floor(g));
    const glm::dvec3 f = g - glm::dvec3(b);
    for (int ch = 0; ch < channels; ++ch) out[ch] = 0.0f;
    for (int c = 0; c < 8; ++c) {
        const glm::ivec3 q = b + glm::ivec3(c & 1, (c >> 1) & 1, c >> 2);
        if (q.x < 0 || q.y < 0 || q.z < 0 || q.x >= m.dims.x || q.y >= m.dims.y || q.z >= m.dims.z) continue;
        const float w = float((c & 1 ? f.x : 1 - f.x) * ((c >> 1) & 1 ? f.y : 1 - f.y) * (c >> 2 ? f.z : 1 - f.z));
        const float* v = grid.data() + m.index(q) * std::size_t(channels);
        for (int ch = 0; ch < channels; ++ch) out[ch] += w * v[ch];
    }
}

// Note [Empty space]
// The march skips bricks of kBrick³ voxels whose samples would all read zero extinction: a
// sample at voxel coordinate g = (p − origin)/h reads voxels ⌊g⌋ and ⌊g⌋ + 1 per axis, so
// brick b (of g + 1, so that the box's half-voxel border before voxel 0 is brick 0) is empty
// when voxels b·kBrick − 1 … (b + 1)·kBrick − 1 all have σ = 0. The march keeps its lattice of
// samples t₀ + (k + ½)Δ and moves on to the first sample at or past the brick's exit, so it
// evaluates the same samples as without skipping except ones that read zero, and the image is
// bit-identical (tested).
class Occupancy {
public:
    static constexpr int kBrick = 8;
    Occupancy() = default;
    Occupancy(const Medium& m, const std::vector<float>& grid) {
        dims_ = (m.dims + 1) / kBrick + 1; // bricks of g + 1 ∈ [½, dims + ½]
        occupied_.assign(std::size_t(dims_.x) * std::size_t(dims_.y) * std::size_t(dims_.z), 0);
        for (std::size_t i = 0; i < m.voxelCount(); ++i) {
            if (grid[4 * i] <= 0.0f) continue;
            // Voxel v is read by samples with ⌊g⌋ ∈ {v − 1, v}: g + 1 ∈ [v, v + 2).
            const glm::ivec3 v = m.coord(i);
            const glm::ivec3 lo = v / kBrick, hi = glm::min((v + 1) / kBrick, dims_ - 1);
            for (int z = lo.z; z <= hi.z; ++z)
                for (int y = lo.y; y <= hi.y; ++y)
                    for (int x = lo.x; x <= hi.x; ++x) occupied_[brickIndex({x, y, z})] = 1;
        }
    }
    /// t of the exit of p's brick along d when the brick is empty, else t (p = eye + t d).
    double emptyUntil(const Medium& m, const glm::dvec3& p, const glm::dvec3& d, double t) const {
        const glm::dvec3 g1 = (p - m.origin) / m.voxelSize + 1.0;
        const glm::ivec3 b = glm::clamp(glm::ivec3(glm::floor(g1 / double(kBrick))), glm::ivec3(0), dims_ - 1);
        if (occupied_[brickIndex(b)]) return t;
        double exit = 1e300;
        for (int a = 0; a < 3; ++a) {
            const double da = d[a] / m.voxelSize;
            if (da == 0.0) continue;
            const double face = double(da > 0.0 ? b[a] + 1 : b[a]) * kBrick;
            exit = std::min(exit, (face - g1[a]) / da);
        }
        return t + std::max(exit, 0.0);
    }

private:
    std::size_t brickIndex(const glm::ivec3& b) const {
        return std::size_t(b.x) + std::size_t(dims_.x) * (std::size_t(b.y) + std::size_t(dims_.y) * std::size_t(b.z));
    }
    glm::ivec3 dims_{0};
    std::vector<std::uint8_t> occupied_;
};

} // namespace

bool clipToMedium(const Medium& m, const glm::dvec3& o, const glm::dvec3& d, double& t0, double& t1) {
    const glm::dvec3 lo = m.origin - 0.5 * m.voxelSize, hi = m.position(m.dims - 1) + 0.5 * m.voxelSize;
    t0 = 0.0;
    t1 = 1e300;
    for (int a = 0; a < 3; ++a) {
        if (std::abs(d[a]) < 1e-300) {
            if (o[a] < lo[a] || o[a] > hi[a]) return false;
            continue;
        }
        double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    return t0 < t1;
}

double extinctionAt(const Medium& m, const glm::dvec3& p) {
    float d;
    sampleTrilinear(m, m.density, 1, p, &d);
    return m.extinction(d);
}

sh::RadianceSH builtInSky(int order) {
    sh::RadianceSH s(order);
    s[0] = glm::dvec3(0.3, 0.4, 0.6) * std::sqrt(4 * std::numbers::pi);
    const std::vector<double> sun = sh::discSH(order, glm::normalize(glm::dvec3(0.6, 0.64, 0.48)), 0.00465);
    for (int k = 0; k < order * order; ++k) s[k] += glm::dvec3(5.0, 4.8, 4.4) * sun[std::size_t(k)];
    return s;
}

Camera defaultCamera(const Medium& m, int width, int height) {
    Camera c;
    c.width = width;
    c.height = height;
    const glm::dvec3 ext = m.voxelSize * glm::dvec3(m.dims);
    const double radius = 0.5 * glm::length(ext);
    c.target = m.centre();
    c.eye = c.target + glm::normalize(glm::dvec3(0.25, 0.2, 1.0)) * (radius / std::tan(0.5 * c.fovDegrees * 3.14159265358979 / 180.0));
    return c;
}

std::vector<float> renderCloud(const Medium& m, const std::vector<float>& radiance, const sh::RadianceSH* background, const Camera& cam,
                               const MarchOptions& o) {
    if (radiance.size() != m.voxelCount() * 3)
        throw InvalidArgument("renderCloud: radiance: expected 3 floats per voxel (" + std::to_string(m.voxelCount() * 3) + ")");
    if (cam.width < 1 || cam.height < 1) throw InvalidArgument("renderCloud: camera: expected a positive image size");
    // σ and σJ, premultiplied (Note in render.h).
    std::vector<float> grid(m.voxelCount() * 4);
    for (std::size_t i = 0; i < m.voxelCount(); ++i) {
        const float s = float(m.extinction(i));
        grid[4 * i] = s;
        for (int ch = 0; ch < 3; ++ch) grid[4 * i + 1 + std::size_t(ch)] = s * radiance[3 * i + std::size_t(ch)];
    }
    const Occupancy occupancy = o.skipEmpty ? Occupancy(m, grid) : Occupancy();
    const ViewFrame view = lookAt(cam.eye, cam.target, "renderCloud");
    const glm::dvec3 fwd = view.forward, right = view.right, up = view.up;
    const double tanHalf = std::tan(0.5 * cam.fovDegrees * 3.14159265358979 / 180.0);
    const double aspect = double(cam.width) / cam.height;
    const double step = o.stepVoxels * m.voxelSize;
    const int order = background ? background->order() : 0;
    std::vector<float> image(std::size_t(cam.width) * std::size_t(cam.height) * 3, 0.0f);
    tbb::parallel_for(tbb::blocked_range<int>(0, cam.height), [&](const tbb::blocked_range<int>& rows) {
        std::vector<double> y(std::size_t(std::max(1, order * order)));
        for (int row = rows.begin(); row < rows.end(); ++row)
            for (int col = 0; col < cam.width; ++col) {
                const double sx = (2.0 * (col + 0.5) / cam.width - 1.0) * tanHalf * aspect;
                const double sy = (1.0 - 2.0 * (row + 0.5) / cam.height) * tanHalf;
                const glm::dvec3 d = glm::normalize(fwd + sx * right + sy * up);
                glm::dvec3 L(0.0);
                double T = 1.0;
                double t0, t1;
                if (clipToMedium(m, cam.eye, d, t0, t1)) {
                    const double first = t0 + 0.5 * step;
                    for (std::int64_t k = 0;; ++k) {
                        const double t = first + double(k) * step;
                        if (!(t < t1 && T > 1e-4)) break;
                        const glm::dvec3 p = cam.eye + t * d;
                        if (o.skipEmpty) {
                            // Note [Empty space]: jump to the first sample past the empty brick.
                            const double exit = occupancy.emptyUntil(m, p, d, t);
                            if (exit > t) {
                                k = std::max(k, std::int64_t(std::ceil((exit - first) / step - 1e-6)) - 1);
                                continue;
                            }
                        }
                        float v[4];
                        sampleTrilinear(m, grid, 4, p, v);
                        if (v[0] <= 0.0f) continue;
                        const double e = std::exp(-double(v[0]) * step);
                        for (int ch = 0; ch < 3; ++ch) L[ch] += T * (1.0 - e) * double(v[1 + ch]) / double(v[0]);
                        T *= e;
                    }
                }
                if (background) {
                    sh::evalBasis(order, d, y); // the light arriving from direction d
                    glm::dvec3 bg(0.0);
                    for (int k = 0; k < order * order; ++k) bg += (*background)[k] * y[std::size_t(k)];
                    L += T * glm::max(bg, glm::dvec3(0.0));
                }
                float* px = image.data() + (std::size_t(row) * std::size_t(cam.width) + std::size_t(col)) * 3;
                for (int ch = 0; ch < 3; ++ch) px[ch] = float(L[ch]);
            }
    });
    return image;
}

} // namespace nimbus::cloud
