// Helpers shared by the SH tests: random band-limited functions and Legendre polynomials.
#pragma once

#include <nimbus/core/random.h>
#include <nimbus/sh/basis.h>

#include <glm/vec3.hpp>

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

} // namespace nimbus::test
