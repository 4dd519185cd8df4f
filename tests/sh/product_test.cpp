// The SH triple product: Gaunt coefficients against closed forms and an independent
// Wigner-3j computation, symmetry, and products of projected functions.
#include "sh_test_util.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/sh/product.h>
#include <nimbus/sh/projection.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <complex>
#include <cstdio>

using namespace nimbus;
using namespace nimbus::sh;

namespace {

double factorial(int n) { return std::tgamma(n + 1.0); }

// Wigner 3j symbol by Racah's formula (exact arithmetic up to double rounding for j ≤ 10).
double wigner3j(int j1, int j2, int j3, int m1, int m2, int m3) {
    if (m1 + m2 + m3 != 0 || j3 < std::abs(j1 - j2) || j3 > j1 + j2) return 0.0;
    if (std::abs(m1) > j1 || std::abs(m2) > j2 || std::abs(m3) > j3) return 0.0;
    const double tri = factorial(j1 + j2 - j3) * factorial(j1 - j2 + j3) * factorial(-j1 + j2 + j3) / factorial(j1 + j2 + j3 + 1);
    const double pre = std::sqrt(tri * factorial(j1 + m1) * factorial(j1 - m1) * factorial(j2 + m2) * factorial(j2 - m2) *
                                 factorial(j3 + m3) * factorial(j3 - m3));
    double sum = 0.0;
    for (int k = 0; k <= j1 + j2 + j3; ++k) {
        const int a = j1 + j2 - j3 - k, b = j1 - m1 - k, c = j2 + m2 - k, d = j3 - j2 + m1 + k, e = j3 - j1 - m2 + k;
        if (a < 0 || b < 0 || c < 0 || d < 0 || e < 0) continue;
        sum += ((k % 2) ? -1.0 : 1.0) / (factorial(k) * factorial(a) * factorial(b) * factorial(c) * factorial(d) * factorial(e));
    }
    const int phase = j1 - j2 - m3;
    return ((phase % 2 + 2) % 2 ? -1.0 : 1.0) * pre * sum;
}

// Complex Gaunt ∫ Y_l1^m1 Y_l2^m2 Y_l3^m3 (complex SH with Condon–Shortley phase).
double complexGaunt(int l1, int m1, int l2, int m2, int l3, int m3) {
    return std::sqrt((2 * l1 + 1) * (2 * l2 + 1) * (2 * l3 + 1) / (4 * kPi)) * wigner3j(l1, l2, l3, 0, 0, 0) *
           wigner3j(l1, l2, l3, m1, m2, m3);
}

// Real SH (Condon–Shortley) in terms of complex ones: Y_l,m = Σ_μ U[m][μ] Y_l^μ with
//   m > 0: ((−1)^m Y^m + Y^−m)/√2 · … (standard unitary transform; see below).
std::complex<double> U(int m, int mu) {
    const double s = 1.0 / std::sqrt(2.0);
    const std::complex<double> i(0, 1);
    if (m == 0) return mu == 0 ? 1.0 : 0.0;
    if (m > 0) {
        if (mu == m) return s;
        if (mu == -m) return s * ((m % 2) ? -1.0 : 1.0);
        return 0.0;
    }
    const int a = -m;
    if (mu == a) return -i * s * 1.0;
    if (mu == -a) return i * s * ((a % 2) ? -1.0 : 1.0);
    return 0.0;
}
// That U maps complex Y_l^μ (with Y^−μ = (−1)^μ conj(Y^μ)) onto real SH: for m > 0,
// (Y^m + (−1)^m Y^−m)/√2 = √2 Re Y^m and for m < 0, i((−1)^a Y^−a − Y^a)/√2 = √2 Im Y^a,
// matching nimbus's Y_l,m = √2 Q C_m and Y_l,−m = √2 Q S_m.

double realGauntFrom3j(int i, int j, int k) {
    const int li = bandOf(i), lj = bandOf(j), lk = bandOf(k);
    const int mi = i - li * (li + 1), mj = j - lj * (lj + 1), mk = k - lk * (lk + 1);
    std::complex<double> sum = 0.0;
    for (int a = -li; a <= li; ++a)
        for (int b = -lj; b <= lj; ++b) {
            const int c = -a - b;
            if (std::abs(c) > lk) continue;
            const std::complex<double> coef = U(mi, a) * U(mj, b) * U(mk, c);
            if (coef == 0.0) continue;
            sum += coef * complexGaunt(li, a, lj, b, lk, c);
        }
    return sum.real();
}
} // namespace

TEST(TripleProduct, KnownValues) {
    constexpr double kTol = 1e-14;
    const TripleProduct tp(4);
    // G(Y00, Y_i, Y_j) = δ_ij / √(4π).
    for (int i = 0; i < 16; ++i)
        for (int j = 0; j < 16; ++j) EXPECT_NEAR(tp.gaunt(0, i, j), i == j ? 0.5 / std::sqrt(kPi) : 0.0, kTol);
    // ∫ Y10 Y10 Y20 = √(45/4π) · (1 1 2; 0 0 0)² = √(45/4π) · 2/15.
    EXPECT_NEAR(tp.gaunt(2, 2, 6), std::sqrt(45.0 / (4.0 * kPi)) * 2.0 / 15.0, kTol);
    // Parity: l1 + l2 + l3 odd vanishes.
    EXPECT_EQ(tp.gaunt(1, 2, 3), 0.0);
}

TEST(TripleProduct, MatchesWigner3jAndIsSymmetric) {
    // Two independent exact computations; both carry only double rounding.
    constexpr double kTol = 1e-12;
    constexpr int kOrder = 5;
    const TripleProduct tp(kOrder);
    const int n = coefficientCount(kOrder);
    int nonZero = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
            for (int k = 0; k < n; ++k) {
                const double g = tp.gaunt(i, j, k);
                ASSERT_NEAR(g, realGauntFrom3j(i, j, k), kTol) << i << " " << j << " " << k;
                EXPECT_EQ(g, tp.gaunt(j, i, k));
                EXPECT_EQ(g, tp.gaunt(k, j, i));
                nonZero += g != 0.0;
            }
    EXPECT_EQ(nonZero, int(tp.entries().size()));
}

TEST(TripleProduct, SparseSizes) {
    for (int order : {3, 4, 5, 6}) {
        const TripleProduct tp(order);
        const double n = coefficientCount(order);
        std::printf("[ measure  ] order %d: %zu non-zero Gaunt coefficients of %.0f (%.1f%%)\n", order, tp.entries().size(),
                    n * n * n, 100.0 * double(tp.entries().size()) / (n * n * n));
    }
    EXPECT_EQ(TripleProduct(1).entries().size(), 1u);
}

// The product of two band-limited functions f, g (order n) projected onto order n: the
// triple product must equal an exact quadrature projection of f·g (to rounding), and the
// truncation error — what f·g has beyond band n−1 — is reported.
TEST(TripleProduct, ProductOfProjectionsAgainstProjectionOfProduct) {
    constexpr double kTol = 1e-12;
    for (int order : {3, 4, 6}) {
        const TripleProduct tp(order);
        const auto a = test::randomCoefficients(order, 1), b = test::randomCoefficients(order, 2);
        const auto c = tp.multiply(a, b);
        auto fg = [&](const glm::dvec3& d) { return evalSum(order, a, d) * evalSum(order, b, d); };
        const auto exact = projectQuadrature(order, fg, 2 * order);
        for (std::size_t i = 0; i < c.size(); ++i) EXPECT_NEAR(c[i], exact[i], kTol) << order << " " << i;
        // Truncation: the full product lives in order 2n−1.
        const auto full = projectQuadrature(2 * order - 1, fg, 2 * order);
        double kept = 0.0, total = 0.0;
        for (std::size_t i = 0; i < full.size(); ++i) {
            total += full[i] * full[i];
            if (i < c.size()) kept += full[i] * full[i];
        }
        std::printf("[ measure  ] order %d triple product: %.2f%% of the product's energy lies beyond band %d\n", order,
                    100.0 * (1.0 - kept / total), order - 1);
        // productMatrix(a) · b is the same product.
        const auto T = tp.productMatrix(a);
        const std::size_t n = c.size();
        for (std::size_t k = 0; k < n; ++k) {
            double s = 0.0;
            for (std::size_t j = 0; j < n; ++j) s += T[k * n + j] * b[j];
            EXPECT_NEAR(s, c[k], kTol);
        }
    }
    EXPECT_THROW(TripleProduct(0), InvalidArgument);
    EXPECT_THROW(TripleProduct(kMaxProductOrder + 1), InvalidArgument);
    const TripleProduct tp(3);
    std::vector<double> four(4), nine(9);
    EXPECT_THROW(tp.multiply(four, nine), InvalidArgument);
}
