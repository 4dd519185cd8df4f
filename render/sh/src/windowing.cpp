#include <nimbus/sh/windowing.h>

#include <nimbus/core/error.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>

namespace nimbus::sh {

std::vector<double> windowWeights(WindowKind kind, double width, int order) {
    requireOrder(order, kMaxShOrder, "sh::windowWeights");
    if (!(width > 0.0) || !std::isfinite(width))
        NIMBUS_THROW(InvalidArgument("sh::windowWeights: width: expected a finite value > 0"));
    std::vector<double> w(std::size_t(order), 0.0);
    for (int l = 0; l < order; ++l) {
        if (l >= width) break;
        const double x = std::numbers::pi * l / width;
        w[std::size_t(l)] = kind == WindowKind::Hanning ? 0.5 * (1.0 + std::cos(x))
                                                        : (l == 0 ? 1.0 : std::sin(x) / x);
    }
    return w;
}

std::vector<double> heatKernelWeights(double lambda, int order) {
    requireOrder(order, kMaxShOrder, "sh::heatKernelWeights");
    std::vector<double> w(static_cast<std::size_t>(order));
    for (int l = 0; l < order; ++l) w[std::size_t(l)] = std::exp(-lambda * l * (l + 1.0));
    return w;
}

std::vector<glm::dvec3> fibonacciSphere(int count) {
    if (count < 1) NIMBUS_THROW(InvalidArgument("sh::fibonacciSphere: count: expected >= 1"));
    std::vector<glm::dvec3> dirs(static_cast<std::size_t>(count));
    const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
    for (int k = 0; k < count; ++k) {
        const double z = 1.0 - (2.0 * k + 1.0) / count;
        const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
        dirs[std::size_t(k)] = {r * std::cos(golden * k), r * std::sin(golden * k), z};
    }
    return dirs;
}

double minimumOnDirections(int order, std::span<const double> coeffs, std::span<const glm::dvec3> dirs) {
    double m = std::numeric_limits<double>::infinity();
    std::vector<double> y(std::size_t(coefficientCount(order)));
    for (const glm::dvec3& d : dirs) {
        evalBasis(order, d, y);
        double v = 0.0;
        for (std::size_t i = 0; i < y.size(); ++i) v += coeffs[i] * y[i];
        m = std::min(m, v);
    }
    return m;
}

NonNegativeWindow windowNonNegative(const RadianceSH& sh, std::span<const glm::dvec3> dirs) {
    for (int c = 0; c < 3; ++c)
        if (sh[0][c] < 0.0)
            NIMBUS_THROW(InvalidArgument("sh::windowNonNegative: coefficient 0, channel " + std::to_string(c) +
                                         ": expected a non-negative mean, got " + std::to_string(sh[0][c])));
    const int order = sh.order();
    auto ok = [&](double lambda) {
        const RadianceSH w = applyWindow(sh, heatKernelWeights(lambda, order));
        const glm::dvec3 m = minimumOnDirections(w, dirs);
        return m.x >= 0.0 && m.y >= 0.0 && m.z >= 0.0;
    };
    NonNegativeWindow result;
    if (ok(0.0)) {
        result.weights = heatKernelWeights(0.0, order);
        return result;
    }
    // Bracket: grow λ until non-negative (as λ → ∞ only the non-negative DC term remains).
    double lo = 0.0, hi = 1e-4;
    while (!ok(hi)) {
        lo = hi;
        hi *= 2.0;
        if (hi > 1e6) { hi = std::numeric_limits<double>::infinity(); break; }
    }
    if (std::isinf(hi)) {
        result.lambda = hi;
        result.weights.assign(std::size_t(order), 0.0);
        result.weights[0] = 1.0;
        return result;
    }
    while (hi - lo > 1e-3 * hi) {
        const double mid = 0.5 * (lo + hi);
        (ok(mid) ? hi : lo) = mid;
    }
    result.lambda = hi;
    result.weights = heatKernelWeights(hi, order);
    return result;
}

} // namespace nimbus::sh
