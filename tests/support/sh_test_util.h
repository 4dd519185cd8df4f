// Helpers shared by the SH tests: random band-limited functions, Legendre polynomials and the
// closed-form SH of a spherical cap.
#pragma once

#include <nimbus/core/random.h>
#include <nimbus/core/constants.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/rotation.h>

#include <glm/vec3.hpp>

#include <cmath>
#include <cstdint>
#include <vector>

namespace nimbus::test {

/// Deterministic coefficients in [−1, 1] (SplitMix64).
inline std::vector<double> randomCoefficients(int order, std::uint64_t seed) {
    std::vector<double> c(static_cast<std::size_t>(sh::coefficientCount(order)));
    SplitMix64 rng(seed);
    for (auto& v : c) v = rng.uniform() * 2.0 - 1.0;
    return c;
}

/// Legendre polynomial P_l(x) by the three-term recurrence.
inline double legendre(int l, double x) {
    if (l == 0) return 1.0;
    double p0 = 1.0, p1 = x;
    for (int k = 2; k <= l; ++k) {
        const double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
    }
    return p1;
}

/// SH of a cap of half-angle α about `axis` with radiance 1, in closed form: zonal
/// coefficients √((2l+1)/4π) 2π ∫_{cos α}^1 P_l, by (P_{l−1} − P_{l+1})/(2l+1), rotated.
inline std::vector<double> capSH(int order, const glm::dvec3& axis, double alpha) {
    std::vector<double> z(static_cast<std::size_t>(order));
    const double x = std::cos(alpha);
    for (int l = 0; l < order; ++l) {
        const double integral = l == 0 ? 1.0 - x : (legendre(l - 1, x) - legendre(l + 1, x)) / (2.0 * l + 1.0);
        z[std::size_t(l)] = std::sqrt((2.0 * l + 1.0) / (4.0 * kPi)) * 2.0 * kPi * integral;
    }
    return sh::rotateZonal(z, axis);
}

} // namespace nimbus::test
