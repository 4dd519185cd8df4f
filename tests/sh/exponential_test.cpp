// exp* and log* in the SH product algebra (nimbus/sh/exponential.h).
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/sh/exponential.h>
#include <nimbus/sh/projection.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

using namespace nimbus;

namespace {
const double kUnitDC = 2.0 * std::sqrt(kPi); // the SH of the constant 1

double l2(const std::vector<double>& a, const std::vector<double>& b) {
    double s = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
    return std::sqrt(s);
}
} // namespace

// exp* of a constant is the scalar exponential exactly; exp*(f) · exp*(−f) = 1 and, for a
// small f, exp*(f) ≈ proj(e^f) up to the truncation of the products (O(‖f‖²) high bands).
TEST(ExpStar, AgreesWithItsAlgebra) {
    const int n = 5;
    const sh::TripleProduct P(n);
    std::vector<double> f(25, 0.0), e(25), g(25), one(25);
    f[0] = -3.0 * kUnitDC;
    sh::expStar(P, f, e);
    EXPECT_NEAR(e[0], std::exp(-3.0) * kUnitDC, 1e-14);
    for (std::size_t i = 1; i < 25; ++i) EXPECT_EQ(e[i], 0.0);
    // A smooth zonal log-visibility, rotated off-axis.
    const glm::dvec3 axis = glm::normalize(glm::dvec3(0.2, 0.9, -0.4));
    const std::vector<double> fz = sh::projectQuadrature(n, [&](const glm::dvec3& w) { return -0.3 * std::max(0.0, glm::dot(w, axis)); }, 16);
    sh::expStar(P, fz, e);
    const std::vector<double> want = sh::projectQuadrature(n, [&](const glm::dvec3& w) { return std::exp(-0.3 * std::max(0.0, glm::dot(w, axis))); }, 16);
    std::printf("exp* vs proj(exp) %.2e\n", l2(e, want));
    EXPECT_LT(l2(e, want), 2e-3);
    std::vector<double> neg(fz);
    for (double& v : neg) v = -v;
    sh::expStar(P, neg, g);
    P.multiply(e, g, one);
    one[0] -= kUnitDC;
    std::vector<double> zero(25, 0.0);
    std::printf("exp*(f) exp*(-f) - 1: %.2e\n", l2(one, zero));
    EXPECT_LT(l2(one, zero), 2e-3);
}

// log* inverts exp*: from the SH of a smooth positive visibility, Newton from zero returns
// an f whose exp* reproduces it to Newton's stopping residual (1e-9 relative; bound 1e-8),
// and f itself is the projection of the pointwise log up to the truncation of the products
// (the same 2e-3 as exp* against proj(e^f) above).
TEST(LogStar, InvertsExpStar) {
    const int n = 5;
    const sh::TripleProduct P(n);
    const glm::dvec3 axis = glm::normalize(glm::dvec3(-0.5, 0.3, 0.8));
    auto visibility = [&](const glm::dvec3& w) { return std::exp(-0.4 * std::max(0.0, glm::dot(w, axis))); };
    const std::vector<double> g = sh::projectQuadrature(n, visibility, 16);
    std::vector<double> f(25, 0.0), back(25);
    sh::logStar(P, g, f, f);
    sh::expStar(P, f, back);
    double gn = 0.0;
    for (double v : g) gn += v * v;
    EXPECT_LT(l2(back, g), 1e-8 * std::sqrt(gn));
    const std::vector<double> want = sh::projectQuadrature(n, [&](const glm::dvec3& w) { return std::log(visibility(w)); }, 16);
    EXPECT_LT(l2(f, want), 2e-3);
    // Too few coefficients are an error, not a read past the end.
    std::vector<double> shortSpan(4);
    EXPECT_THROW(sh::expStar(P, shortSpan, back), InvalidArgument);
}
