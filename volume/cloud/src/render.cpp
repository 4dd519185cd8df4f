#include <nimbus/cloud/render.h>

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/sampling.h>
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
    Occupancy(const Medium& m, const std::vector<float>& grid, int channels) {
        dims_ = (m.dims + 1) / kBrick + 1; // bricks of g + 1 ∈ [½, dims + ½]
        occupied_.assign(std::size_t(dims_.x) * std::size_t(dims_.y) * std::size_t(dims_.z), 0);
        for (std::size_t i = 0; i < m.voxelCount(); ++i) {
            if (grid[std::size_t(channels) * i] <= 0.0f) continue;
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

// The medium's box: the voxel centres ± half a voxel.
struct Box {
    glm::dvec3 lo, hi;
};
Box boxOf(const Medium& m) { return {m.origin - 0.5 * m.voxelSize, m.position(m.dims - 1) + 0.5 * m.voxelSize}; }

} // namespace

bool clipToMedium(const Medium& m, const glm::dvec3& o, const glm::dvec3& d, double& t0, double& t1) {
    const auto [lo, hi] = boxOf(m);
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
    // Past the box's faces the trilinear lookup still reaches the outermost voxels (up to the
    // next centre out), but the medium ends there: the march and the sweeps stop at the box, and
    // a reference path from a camera outside it must not collide in a shell that they do not
    // have (half a voxel deep: 1.2 optical depths of the thick-voxel test's sphere at 10 per voxel).
    const auto [lo, hi] = boxOf(m);
    if (!(p.x >= lo.x && p.y >= lo.y && p.z >= lo.z && p.x <= hi.x && p.y <= hi.y && p.z <= hi.z)) return 0.0;
    float d;
    sampleTrilinear(m, m.density, 1, p, &d);
    return m.extinction(d);
}

DeltaSun builtInSun() { return {glm::normalize(glm::dvec3(0.6, 0.64, 0.48)), glm::dvec3(5.0, 4.8, 4.4)}; }

sh::RadianceSH sunSH(const DeltaSun& sun, int order) {
    sh::RadianceSH s(order);
    std::vector<double> y(std::size_t(order * order));
    sh::evalBasis(order, glm::normalize(sun.direction), y);
    for (int k = 0; k < order * order; ++k) s[k] = sun.irradiance * y[std::size_t(k)];
    return s;
}

std::optional<DeltaSun> findSun(const sh::RgbImageView& img) {
    sh::requireValidImage(img, "cloud findSun");
    const int w = img.width, h = img.height;
    auto luminance = [](const glm::dvec3& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; };
    std::vector<double> rowOmega(static_cast<std::size_t>(h));
    for (int row = 0; row < h; ++row) rowOmega[std::size_t(row)] = 2.0 * kPi / w * (std::cos(kPi * row / h) - std::cos(kPi * (row + 1) / h));
    double total = 0.0, peak = 0.0;
    int peakCol = 0, peakRow = 0;
    for (int row = 0; row < h; ++row)
        for (int col = 0; col < w; ++col) {
            const double y = luminance(img.pixel(col, row));
            total += std::max(y, 0.0) * rowOmega[std::size_t(row)];
            if (y > peak) peak = y, peakCol = col, peakRow = row;
        }
    if (!(peak > 0.0)) return std::nullopt;
    const glm::dvec3 axis = sh::latLongPixelDirection(peakCol, peakRow, w, h);
    const double cosCone = std::cos(kSunCone);
    // The rows the cone can reach, then every pixel of them within it.
    const double theta = std::acos(std::clamp(axis.y, -1.0, 1.0));
    const int r0 = std::max(0, int(std::floor((theta - kSunCone) / kPi * h)) - 1), r1 = std::min(h - 1, int(std::ceil((theta + kSunCone) / kPi * h)) + 1);
    glm::dvec3 irradiance(0.0), weighted(0.0);
    double power = 0.0;
    for (int row = r0; row <= r1; ++row)
        for (int col = 0; col < w; ++col) {
            const glm::dvec3 d = sh::latLongPixelDirection(col, row, w, h);
            if (glm::dot(d, axis) < cosCone) continue;
            const glm::dvec3 c = img.pixel(col, row);
            const double y = luminance(c);
            if (y < kSunPeakShare * peak) continue;
            const double omega = rowOmega[std::size_t(row)];
            irradiance += c * omega;
            weighted += d * (y * omega);
            power += y * omega;
        }
    if (!(power >= kSunShare * total) || glm::length(weighted) == 0.0) return std::nullopt;
    return DeltaSun{glm::normalize(weighted), glm::max(irradiance, glm::dvec3(0.0))};
}

sh::RadianceSH builtInSky(int order, bool withSun) {
    sh::RadianceSH s(order);
    s[0] = glm::dvec3(0.3, 0.4, 0.6) * std::sqrt(4 * std::numbers::pi);
    if (!withSun) return s;
    const DeltaSun sun = builtInSun();
    const std::vector<double> disc = sh::discSH(order, sun.direction, 0.00465);
    for (int k = 0; k < order * order; ++k) s[k] += sun.irradiance * disc[std::size_t(k)];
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
                               const MarchOptions& o, const SunScattering* sun) {
    if (radiance.size() != m.voxelCount() * 3)
        throw InvalidArgument("renderCloud: radiance: expected 3 floats per voxel (" + std::to_string(m.voxelCount() * 3) + ")");
    if (cam.width < 1 || cam.height < 1) throw InvalidArgument("renderCloud: camera: expected a positive image size");
    if (sun && sun->opticalDepth.size() != m.voxelCount())
        throw InvalidArgument("renderCloud: sun: expected an optical depth per voxel (" + std::to_string(m.voxelCount()) + ")");
    // σ and σJ, premultiplied (Note in render.h), and σ τ_sun with a sun (Note [Forward scattering]).
    const int channels = sun ? 5 : 4;
    std::vector<float> grid(m.voxelCount() * std::size_t(channels));
    for (std::size_t i = 0; i < m.voxelCount(); ++i) {
        const float s = float(m.extinction(i));
        float* g = grid.data() + i * std::size_t(channels);
        g[0] = s;
        for (int ch = 0; ch < 3; ++ch) g[1 + ch] = s * radiance[3 * i + std::size_t(ch)];
        if (sun) g[4] = s * sun->opticalDepth[i];
    }
    const Occupancy occupancy = o.skipEmpty ? Occupancy(m, grid, channels) : Occupancy();
    // The sun's phase towards the eye depends on the ray's direction only: E p_HG(ω_sun · d).
    const glm::dvec3 toSun = sun ? glm::normalize(sun->sun.direction) : glm::dvec3(0.0);
    const double sunScale = sun ? sun->extinctionScale : 1.0, sunAlbedo = sun ? sun->albedo : 0.0;
    const double sunG = sun ? sun->g : 0.0;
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
                // With a sun (Note [Forward scattering]): ∫ Tr σ_t e^{−τ_sun} ds in the true medium,
                // the light that reaches the eye unscattered on both legs (per unit albedo and E).
                double unscattered = 0.0, Ttrue = 1.0;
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
                        float v[5];
                        sampleTrilinear(m, grid, channels, p, v);
                        if (v[0] <= 0.0f) continue;
                        const double e = std::exp(-double(v[0]) * step);
                        for (int ch = 0; ch < 3; ++ch) L[ch] += T * (1.0 - e) * double(v[1 + ch]) / double(v[0]);
                        if (sun) {
                            const double et = std::exp(-double(v[0]) * sunScale * step);
                            unscattered += Ttrue * (1.0 - et) * std::exp(-double(v[4]) / double(v[0]));
                            Ttrue *= et;
                        }
                        T *= e;
                    }
                }
                if (sun) {
                    const double p = henyeyGreenstein(glm::dot(toSun, d), sunG) - (1.0 - sunG) / (4.0 * kPi);
                    L = glm::max(L + unscattered * sunAlbedo * p * sun->sun.irradiance, glm::dvec3(0.0));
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
