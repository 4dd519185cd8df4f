// Tests of the SH basis: orthonormality, closed forms, stability at the poles and at high
// order, and the hard-coded float path against the double recurrence.
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/projection.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <vector>

using namespace nimbus;
using namespace nimbus::sh;

namespace {
}

TEST(Basis, IndexAndCounts) {
    EXPECT_EQ(index(0, 0), 0);
    EXPECT_EQ(index(1, -1), 1);
    EXPECT_EQ(index(1, 0), 2);
    EXPECT_EQ(index(1, 1), 3);
    EXPECT_EQ(index(2, -2), 4);
    EXPECT_EQ(index(2, 2), 8);
    EXPECT_EQ(coefficientCount(3), 9);
    EXPECT_EQ(coefficientCount(32), 1024);
    for (int l = 0; l < 40; ++l)
        for (int m = -l; m <= l; ++m) EXPECT_EQ(bandOf(index(l, m)), l);
}

// Closed forms of bands 0–2 (Sloan's table, Condon–Shortley phase) at fixed directions.
TEST(Basis, ClosedFormsBandsZeroToTwo) {
    // Exact up to the rounding of a dozen double operations.
    constexpr double kTol = 1e-14;
    const std::vector<glm::dvec3> dirs = {
        {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, glm::normalize(glm::dvec3(0.3, -0.5, 0.81)),
        glm::normalize(glm::dvec3(-1, -1, -1))};
    for (const auto& d : dirs) {
        const double x = d.x, y = d.y, z = d.z;
        const double expected[9] = {0.5 / std::sqrt(kPi),
                                    -std::sqrt(3 / (4 * kPi)) * y,
                                    std::sqrt(3 / (4 * kPi)) * z,
                                    -std::sqrt(3 / (4 * kPi)) * x,
                                    0.5 * std::sqrt(15 / kPi) * x * y,
                                    -0.5 * std::sqrt(15 / kPi) * y * z,
                                    0.25 * std::sqrt(5 / kPi) * (3 * z * z - 1),
                                    -0.5 * std::sqrt(15 / kPi) * x * z,
                                    0.25 * std::sqrt(15 / kPi) * (x * x - y * y)};
        const auto y9 = evalBasis(3, d);
        for (int i = 0; i < 9; ++i) EXPECT_NEAR(y9[std::size_t(i)], expected[i], kTol) << "i=" << i << " dir " << x << "," << y << "," << z;
    }
}

// ∫ Y_i Y_j = δ_ij to l = 31 with a Gauss rule exact for the degree-62 integrands.
TEST(Basis, OrthonormalToBand31) {
    constexpr int kOrder = kMaxTestedOrder; // bands 0…31
    // Off-diagonal: the rule is exact, so only rounding of ~2000-term sums remains.
    constexpr double kOffDiagonal = 1e-10;
    constexpr double kDiagonal = 1e-10;
    const SphereQuadrature q = sphereQuadrature(kOrder); // exact to degree 63
    const std::size_t n = std::size_t(coefficientCount(kOrder));
    std::vector<double> y(q.dirs.size() * n);
    for (std::size_t p = 0; p < q.dirs.size(); ++p)
        evalBasis(kOrder, q.dirs[p], std::span<double>(y).subspan(p * n, n));
    double worstOff = 0.0, worstDiag = 0.0;
    std::vector<double> gram(n * n, 0.0);
    for (std::size_t p = 0; p < q.dirs.size(); ++p) {
        const double* yp = &y[p * n];
        const double w = q.weights[p];
        for (std::size_t i = 0; i < n; ++i) {
            const double wi = w * yp[i];
            double* row = &gram[i * n];
            for (std::size_t j = i; j < n; ++j) row[j] += wi * yp[j];
        }
    }
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = i; j < n; ++j) {
            if (i == j) worstDiag = std::max(worstDiag, std::abs(gram[i * n + j] - 1.0));
            else worstOff = std::max(worstOff, std::abs(gram[i * n + j]));
        }
    EXPECT_LE(worstOff, kOffDiagonal);
    EXPECT_LE(worstDiag, kDiagonal);
}

// Addition theorem: Σ_m Y_l,m(d)² = (2l+1)/(4π) for every d; it bounds every value by
// √((2l+1)/4π) and catches any overflow or lost precision at the poles and axes.
TEST(Basis, FiniteAndBoundedAtPolesAxesAndBand31) {
    // Relative rounding of a 63-term sum of squares of recurrence values.
    constexpr double kRel = 1e-12;
    std::vector<glm::dvec3> dirs = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},  {0, -1, 0},
                                    {0, 0, 1},  {0, 0, -1}, {1e-300, 0, 1}, {0, 1e-12, -1},
                                    {1, 1e-15, 0}};
    for (const auto& d : uniformSphereDirections(200, 7)) dirs.push_back(d);
    for (const auto& d : dirs) {
        const auto y = evalBasis(kMaxTestedOrder, d);
        for (int l = 0; l < kMaxTestedOrder; ++l) {
            double sum = 0.0;
            for (int m = -l; m <= l; ++m) {
                const double v = y[std::size_t(index(l, m))];
                ASSERT_TRUE(std::isfinite(v)) << "l=" << l << " m=" << m;
                sum += v * v;
            }
            const double expected = (2.0 * l + 1.0) / (4.0 * kPi);
            EXPECT_NEAR(sum, expected, kRel * expected) << "l=" << l << " dir " << d.x << "," << d.y << "," << d.z;
        }
    }
}

// At the poles only m = 0 survives, with Y_l,0(±Z) = (±1)^l √((2l+1)/4π).
TEST(Basis, PolesAreExact) {
    constexpr double kTol = 1e-13; // rounding in the three-term recurrence up to l = 31
    for (double s : {1.0, -1.0}) {
        const auto y = evalBasis(kMaxTestedOrder, glm::dvec3(0, 0, s));
        for (int l = 0; l < kMaxTestedOrder; ++l)
            for (int m = -l; m <= l; ++m) {
                const double expected = m == 0 ? std::pow(s, l) * std::sqrt((2.0 * l + 1.0) / (4.0 * kPi)) : 0.0;
                EXPECT_NEAR(y[std::size_t(index(l, m))], expected, kTol) << "l=" << l << " m=" << m;
            }
    }
}

// Parity: Y_l,m(−d) = (−1)^l Y_l,m(d).
TEST(Basis, Parity) {
    constexpr double kTol = 1e-12;
    for (const auto& d : uniformSphereDirections(50, 3)) {
        const auto a = evalBasis(kMaxTestedOrder, d), b = evalBasis(kMaxTestedOrder, -d);
        for (int i = 0; i < coefficientCount(kMaxTestedOrder); ++i)
            EXPECT_NEAR(b[std::size_t(i)], (bandOf(i) % 2 ? -1.0 : 1.0) * a[std::size_t(i)], kTol);
    }
}

TEST(Basis, FloatPathMatchesRecurrence) {
    // Float rounding: eps_f = 6e-8 times the largest intermediate term (35 z⁴ · 0.106 ≈ 3.7
    // in Y_4,0) times a few operations; 2e-6 absolute bounds it with margin.
    constexpr double kFloatVsDouble = 2e-6;
    std::vector<glm::dvec3> dirs = uniformSphereDirections(5000, 11);
    for (glm::dvec3 a : {glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0), glm::dvec3(0, 0, 1)}) {
        dirs.push_back(a);
        dirs.push_back(-a);
    }
    for (int order = 1; order <= kMaxFastOrder; ++order) {
        std::vector<float> f(std::size_t(coefficientCount(order)));
        for (const auto& d : dirs) {
            const auto ref = evalBasis(order, d);
            evalBasisFast(order, glm::vec3(d), f);
            for (std::size_t i = 0; i < f.size(); ++i)
                ASSERT_NEAR(f[i], ref[i], kFloatVsDouble) << "order " << order << " i=" << i;
        }
    }
}

TEST(Basis, BatchMatchesSingle) {
    for (int order : {3, 5, 9}) {
        const std::size_t n = std::size_t(coefficientCount(order));
        std::vector<glm::vec3> dirs;
        for (const auto& d : uniformSphereDirections(64, 5)) dirs.emplace_back(d);
        std::vector<float> batch(dirs.size() * n), one(n);
        evalBasisBatch(order, dirs, batch);
        for (std::size_t k = 0; k < dirs.size(); ++k) {
            if (order <= kMaxFastOrder) {
                evalBasisFast(order, dirs[k], one);
                for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(batch[k * n + i], one[i]);
            } else {
                const auto ref = evalBasis(order, glm::dvec3(dirs[k]));
                for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(batch[k * n + i], float(ref[i]));
            }
        }
    }
}

TEST(Basis, NonUnitDirectionsAreNormalised) {
    const auto a = evalBasis(8, glm::dvec3(0.2, -0.4, 0.1));
    const auto b = evalBasis(8, glm::normalize(glm::dvec3(0.2, -0.4, 0.1)) * 1.0);
    for (std::size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 1e-15);
}

TEST(Basis, BadInputsThrow) {
    EXPECT_THROW(evalBasis(0, glm::dvec3(0, 0, 1)), InvalidArgument);
    EXPECT_THROW(evalBasis(3, glm::dvec3(0, 0, 0)), InvalidArgument);
    EXPECT_THROW(evalBasis(3, glm::dvec3(NAN, 0, 1)), InvalidArgument);
    EXPECT_THROW(evalBasis(3, glm::dvec3(INFINITY, 0, 1)), InvalidArgument);
    EXPECT_THROW(evalBasis(2, 3, glm::dvec3(0, 0, 1)), InvalidArgument);
    EXPECT_THROW(evalBasis(-1, 0, glm::dvec3(0, 0, 1)), InvalidArgument);
    std::vector<double> small(3);
    EXPECT_THROW(evalBasis(3, glm::dvec3(0, 0, 1), small), InvalidArgument);
}
