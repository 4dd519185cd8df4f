#include <nimbus/sh/projection.h>

#include <nimbus/core/constants.h>
#include <nimbus/core/sampling.h>

#include <nimbus/core/error.h>
#include <nimbus/core/random.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <string>

namespace nimbus::sh {

namespace {


void requireCount(int n, const char* who, const char* what) {
    if (n < 1)
        NIMBUS_THROW(InvalidArgument(std::string(who) + ": " + what + ": expected >= 1, got " +
                                     std::to_string(n)));
}

RadianceSH projectDirections(int order, const RadianceFunction& f,
                             const std::vector<glm::dvec3>& dirs, double weight) {
    RadianceSH out(order);
    std::vector<double> y(out.size());
    for (const glm::dvec3& d : dirs) {
        evalBasis(order, d, y);
        const glm::dvec3 v = f(d) * weight;
        for (std::size_t i = 0; i < y.size(); ++i) out[i] += y[i] * v;
    }
    return out;
}

} // namespace

RadianceSH projectSamples(int order, std::span<const RadianceSample> samples) {
    requireOrder(order, kMaxShOrder, "sh::projectSamples");
    RadianceSH out(order);
    std::vector<double> y(out.size());
    for (const RadianceSample& s : samples) {
        evalBasis(order, s.dir, y);
        const glm::dvec3 v = s.radiance * s.weight;
        for (std::size_t i = 0; i < y.size(); ++i) out[i] += y[i] * v;
    }
    return out;
}

std::vector<glm::dvec3> uniformSphereDirections(int count, std::uint64_t seed) {
    requireCount(count, "sh::uniformSphereDirections", "count");
    SplitMix64 rng(seed);
    std::vector<glm::dvec3> dirs(static_cast<std::size_t>(count));
    for (auto& d : dirs) {
        const double u = rng.uniform();
        const double v = rng.uniform();
        d = sphereFromSquare(u, v);
    }
    return dirs;
}

std::vector<glm::dvec3> stratifiedSphereDirections(int strata, std::uint64_t seed) {
    requireCount(strata, "sh::stratifiedSphereDirections", "strata");
    SplitMix64 rng(seed);
    std::vector<glm::dvec3> dirs;
    dirs.reserve(std::size_t(strata) * std::size_t(strata));
    for (int a = 0; a < strata; ++a)
        for (int b = 0; b < strata; ++b) {
            const double u = (a + rng.uniform()) / strata;
            const double v = (b + rng.uniform()) / strata;
            dirs.push_back(sphereFromSquare(u, v));
        }
    return dirs;
}

RadianceSH projectMonteCarlo(int order, const RadianceFunction& f, int sampleCount,
                             std::uint64_t seed) {
    requireOrder(order, kMaxShOrder, "sh::projectMonteCarlo");
    const auto dirs = uniformSphereDirections(sampleCount, seed);
    return projectDirections(order, f, dirs, 4.0 * kPi / sampleCount);
}

RadianceSH projectStratified(int order, const RadianceFunction& f, int strata,
                             std::uint64_t seed) {
    requireOrder(order, kMaxShOrder, "sh::projectStratified");
    const auto dirs = stratifiedSphereDirections(strata, seed);
    return projectDirections(order, f, dirs, 4.0 * kPi / double(dirs.size()));
}

void gaussLegendre(int n, std::vector<double>& nodes, std::vector<double>& weights) {
    requireCount(n, "sh::gaussLegendre", "n");
    nodes.assign(std::size_t(n), 0.0);
    weights.assign(std::size_t(n), 0.0);
    // Newton iteration on P_n from Tricomi's initial guess (Numerical Recipes' gauleg).
    for (int i = 0; i < (n + 1) / 2; ++i) {
        double z = std::cos(kPi * (i + 0.75) / (n + 0.5));
        double pp = 1.0;
        for (int iter = 0; iter < 100; ++iter) {
            double p1 = 1.0, p2 = 0.0;
            for (int j = 1; j <= n; ++j) {
                const double p3 = p2;
                p2 = p1;
                p1 = ((2.0 * j - 1.0) * z * p2 - (j - 1.0) * p3) / j;
            }
            pp = n * (z * p1 - p2) / (z * z - 1.0);
            const double dz = p1 / pp;
            z -= dz;
            if (std::abs(dz) <= 1e-15) break;
        }
        const double w = 2.0 / ((1.0 - z * z) * pp * pp);
        nodes[std::size_t(i)] = -z;
        nodes[std::size_t(n - 1 - i)] = z;
        weights[std::size_t(i)] = w;
        weights[std::size_t(n - 1 - i)] = w;
    }
}

SphereQuadrature sphereQuadrature(int nodes) {
    requireCount(nodes, "sh::sphereQuadrature", "nodes");
    std::vector<double> z, wz;
    gaussLegendre(nodes, z, wz);
    const int nPhi = 2 * nodes;
    SphereQuadrature q;
    q.dirs.reserve(std::size_t(nodes) * std::size_t(nPhi));
    q.weights.reserve(q.dirs.capacity());
    for (int a = 0; a < nodes; ++a) {
        const double r = std::sqrt(std::max(0.0, 1.0 - z[std::size_t(a)] * z[std::size_t(a)]));
        for (int b = 0; b < nPhi; ++b) {
            const double phi = 2.0 * kPi * (b + 0.5) / nPhi;
            q.dirs.push_back({r * std::cos(phi), r * std::sin(phi), z[std::size_t(a)]});
            q.weights.push_back(wz[std::size_t(a)] * 2.0 * kPi / nPhi);
        }
    }
    return q;
}

RadianceSH projectQuadrature(int order, const RadianceFunction& f, int nodes) {
    requireOrder(order, kMaxShOrder, "sh::projectQuadrature");
    const SphereQuadrature q = sphereQuadrature(nodes);
    RadianceSH out(order);
    std::vector<double> y(out.size());
    for (std::size_t k = 0; k < q.dirs.size(); ++k) {
        evalBasis(order, q.dirs[k], y);
        const glm::dvec3 v = f(q.dirs[k]) * q.weights[k];
        for (std::size_t i = 0; i < y.size(); ++i) out[i] += y[i] * v;
    }
    return out;
}

std::vector<double> projectQuadrature(int order, const ScalarFunction& f, int nodes) {
    requireOrder(order, kMaxShOrder, "sh::projectQuadrature");
    const SphereQuadrature q = sphereQuadrature(nodes);
    std::vector<double> out(std::size_t(coefficientCount(order)), 0.0), y(out.size());
    for (std::size_t k = 0; k < q.dirs.size(); ++k) {
        evalBasis(order, q.dirs[k], y);
        const double v = f(q.dirs[k]) * q.weights[k];
        for (std::size_t i = 0; i < y.size(); ++i) out[i] += y[i] * v;
    }
    return out;
}

RadianceSH projectLatLong(int order, const RgbImageView& image) {
    requireOrder(order, kMaxShOrder, "sh::projectLatLong");
    requireValidImage(image, "sh::projectLatLong");
    RadianceSH out(order);
    std::vector<double> y(out.size());
    std::vector<glm::dvec3> rowSum(out.size());
    const int w = image.width, h = image.height;
    for (int row = 0; row < h; ++row) {
        const double cosTop = std::cos(kPi * row / h), cosBottom = std::cos(kPi * (row + 1) / h);
        const double solidAngle = 2.0 * kPi / w * (cosTop - cosBottom);
        for (auto& s : rowSum) s = glm::dvec3(0.0);
        for (int col = 0; col < w; ++col) {
            evalBasis(order, latLongPixelDirection(col, row, w, h), y);
            const glm::dvec3 v = image.pixel(col, row);
            for (std::size_t i = 0; i < y.size(); ++i) rowSum[i] += y[i] * v;
        }
        for (std::size_t i = 0; i < y.size(); ++i) out[i] += rowSum[i] * solidAngle;
    }
    return out;
}

RadianceSH projectAngularMap(int order, const RgbImageView& image) {
    requireOrder(order, kMaxShOrder, "sh::projectAngularMap");
    requireValidImage(image, "sh::projectAngularMap");
    const int w = image.width, h = image.height;
    if (w != h)
        NIMBUS_THROW(InvalidArgument("sh::projectAngularMap: image size: expected a square image, got " +
                                     std::to_string(w) + "x" + std::to_string(h)));
    constexpr int kSub = 4;
    const double du = 2.0 / w, dv = 2.0 / h;
    RadianceSH out(order);
    std::vector<double> y(out.size());
    for (int row = 0; row < h; ++row)
        for (int col = 0; col < w; ++col) {
            // Solid angle of the pixel: ∫ π sin(πr)/r du dv over its part of the unit disc.
            double omega = 0.0;
            for (int a = 0; a < kSub; ++a)
                for (int b = 0; b < kSub; ++b) {
                    const double u = -1.0 + (col + (b + 0.5) / kSub) * du;
                    const double v = 1.0 - (row + (a + 0.5) / kSub) * dv;
                    const double r = std::sqrt(u * u + v * v);
                    if (r > 1.0) continue;
                    omega += r > 0.0 ? kPi * std::sin(kPi * r) / r : kPi * kPi;
                }
            omega *= du * dv / (kSub * kSub);
            if (omega == 0.0) continue;
            glm::dvec3 dir;
            if (!angularMapPixelDirection(col, row, w, h, dir)) {
                // Centre outside the disc but a corner inside: use the rim direction.
                dir = {0.0, 0.0, -1.0};
            }
            evalBasis(order, dir, y);
            const glm::dvec3 v = image.pixel(col, row) * omega;
            for (std::size_t i = 0; i < y.size(); ++i) out[i] += y[i] * v;
        }
    return out;
}

} // namespace nimbus::sh
