// SH rotation: closed forms, rotate-then-project = project-then-rotate, energy, composition,
// identity, 180° turns, zonal rotation.
#include "sh_test_util.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/sh/projection.h>
#include <nimbus/sh/rotation.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include <cmath>

using namespace nimbus;
using namespace nimbus::sh;

namespace {
const glm::dmat3 kSomeRotation = rotationAboutAxis(glm::dvec3(0.234, -0.642, 0.829), 0.423);
} // namespace

// Band 1 in the Condon–Shortley basis (−y, z, −x), as google/spherical-harmonics states it:
// [[R11, −R12, R10], [−R21, R22, −R20], [R01, −R02, R00]] with R_ij = row i, column j.
TEST(Rotation, BandOneClosedForm) {
    constexpr double kTol = 1e-15;
    const ShRotation rot(kSomeRotation, 2);
    auto R = [&](int i, int j) { return kSomeRotation[j][i]; };
    const double expected[3][3] = {{R(1, 1), -R(1, 2), R(1, 0)}, {-R(2, 1), R(2, 2), -R(2, 0)}, {R(0, 1), -R(0, 2), R(0, 0)}};
    for (int m = -1; m <= 1; ++m)
        for (int n = -1; n <= 1; ++n) EXPECT_NEAR(rot.bandEntry(1, m, n), expected[m + 1][n + 1], kTol);
}

// A rotation by α about +Z mixes only (m, −m) pairs: cos(mα) on the diagonal and ±sin(mα)
// off it, at every band.
TEST(Rotation, ZAxisClosedForm) {
    constexpr double kTol = 1e-12;
    const double alpha = kPi / 4;
    const ShRotation rot(rotationAboutAxis({0, 0, 1}, alpha), 12);
    for (int l = 0; l < 12; ++l)
        for (int m = -l; m <= l; ++m)
            for (int n = -l; n <= l; ++n) {
                double expected = 0.0;
                if (m == n) expected = std::cos(std::abs(m) * alpha);
                else if (m == -n) expected = (m > 0 ? -1.0 : 1.0) * std::sin(std::abs(m) * alpha);
                // g(ω) = f(Rᵀω): the coefficient pair rotates like (cos mφ, sin mφ) under φ → φ − α.
                EXPECT_NEAR(rot.bandEntry(l, m, n), expected, kTol) << "l=" << l << " m=" << m << " n=" << n;
            }
}

// The defining property: the rotated coefficients are those of g(ω) = f(Rᵀω), found by an
// exact quadrature of g. Orders up to 16 (bands 0…15).
TEST(Rotation, RotateThenProjectEqualsProjectThenRotate) {
    // The quadrature is exact for band-limited g; what remains is rounding of the recurrence
    // (~1e-13 at band 15).
    constexpr double kTol = 1e-10;
    for (int order : {2, 3, 5, 9, 16}) {
        const auto c = test::randomCoefficients(order, 100 + std::uint64_t(order));
        const ShRotation rot(kSomeRotation, order);
        const auto rotated = rot.apply(c);
        const glm::dmat3 inv = glm::transpose(kSomeRotation);
        const auto projected = projectQuadrature(order, [&](const glm::dvec3& d) { return evalSum(order, c, inv * d); }, order);
        for (std::size_t i = 0; i < c.size(); ++i) EXPECT_NEAR(rotated[i], projected[i], kTol) << "order " << order << " i=" << i;
    }
}

TEST(Rotation, PerBandEnergyPreservedToBand20) {
    // Orthogonal band matrices keep Σ_m c_l,m² exactly; rounding grows with the recurrence
    // depth but stays near 1e-13 relative at l = 20.
    constexpr double kRel = 1e-12;
    constexpr int kOrder = 21;
    const auto c = test::randomCoefficients(kOrder, 5);
    for (const glm::dmat3& R : {kSomeRotation, rotationAboutAxis({1, 1, 0}, 2.9), rotationAboutAxis({0, 1, 0}, kPi / 2)}) {
        const auto out = ShRotation(R, kOrder).apply(c);
        for (int l = 0; l < kOrder; ++l) {
            double a = 0.0, b = 0.0;
            for (int m = -l; m <= l; ++m) {
                a += c[std::size_t(index(l, m))] * c[std::size_t(index(l, m))];
                b += out[std::size_t(index(l, m))] * out[std::size_t(index(l, m))];
            }
            EXPECT_NEAR(b, a, kRel * a) << "band " << l;
        }
    }
}

TEST(Rotation, CompositionAndIdentity) {
    constexpr double kTol = 1e-11;
    constexpr int kOrder = 12;
    const glm::dmat3 A = kSomeRotation, B = rotationAboutAxis({-0.43, 0.19, 0.634}, 1.1);
    const auto c = test::randomCoefficients(kOrder, 17);
    const auto ab = ShRotation(A * B, kOrder).apply(c);
    const auto aThenB = ShRotation(A, kOrder).apply(ShRotation(B, kOrder).apply(c));
    for (std::size_t i = 0; i < c.size(); ++i) EXPECT_NEAR(ab[i], aThenB[i], kTol) << i;
    const ShRotation id(glm::dmat3(1.0), kOrder);
    for (int l = 0; l < kOrder; ++l)
        for (int m = -l; m <= l; ++m)
            for (int n = -l; n <= l; ++n) EXPECT_NEAR(id.bandEntry(l, m, n), m == n ? 1.0 : 0.0, 1e-14);
    // Inverse: R then Rᵀ is the identity.
    const auto back = ShRotation(glm::transpose(A), kOrder).apply(ShRotation(A, kOrder).apply(c));
    for (std::size_t i = 0; i < c.size(); ++i) EXPECT_NEAR(back[i], c[i], kTol);
}

// A half turn about a coordinate axis maps every basis function to ±itself, so the band
// matrix is diagonal with the sign Y_i(Rᵀd)/Y_i(d) at any generic d.
TEST(Rotation, HalfTurnsAboutEachAxis) {
    constexpr double kTol = 1e-12;
    constexpr int kOrder = 10;
    const glm::dvec3 d = glm::normalize(glm::dvec3(0.31, -0.52, 0.79));
    for (const glm::dvec3 axis : {glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0), glm::dvec3(0, 0, 1)}) {
        const glm::dmat3 R = rotationAboutAxis(axis, kPi);
        const ShRotation rot(R, kOrder);
        const auto y = evalBasis(kOrder, d), yr = evalBasis(kOrder, glm::transpose(R) * d);
        for (int l = 0; l < kOrder; ++l)
            for (int m = -l; m <= l; ++m)
                for (int n = -l; n <= l; ++n) {
                    const double sign = yr[std::size_t(index(l, m))] / y[std::size_t(index(l, m))];
                    EXPECT_NEAR(rot.bandEntry(l, m, n), m == n ? std::round(sign) : 0.0, kTol)
                        << "axis " << axis.x << axis.y << axis.z << " l=" << l << " m=" << m << " n=" << n;
                }
    }
}

TEST(Rotation, RgbEqualsPerChannel) {
    RadianceSH sh(4);
    const auto r = test::randomCoefficients(4, 1), g = test::randomCoefficients(4, 2), b = test::randomCoefficients(4, 3);
    for (std::size_t i = 0; i < sh.size(); ++i) sh[i] = {r[i], g[i], b[i]};
    const ShRotation rot(kSomeRotation, 4);
    const RadianceSH out = rot.apply(sh);
    const auto rr = rot.apply(r), gr = rot.apply(g), br = rot.apply(b);
    for (std::size_t i = 0; i < sh.size(); ++i) {
        EXPECT_DOUBLE_EQ(out[i].x, rr[i]);
        EXPECT_DOUBLE_EQ(out[i].y, gr[i]);
        EXPECT_DOUBLE_EQ(out[i].z, br[i]);
    }
}

TEST(Rotation, ZonalRotationMatchesGeneralRotation) {
    constexpr double kTol = 1e-11;
    constexpr int kOrder = 16;
    std::vector<double> zonal(kOrder);
    for (int l = 0; l < kOrder; ++l) zonal[std::size_t(l)] = 1.0 / (1.0 + l);
    std::vector<double> full(std::size_t(coefficientCount(kOrder)), 0.0);
    for (int l = 0; l < kOrder; ++l) full[std::size_t(index(l, 0))] = zonal[std::size_t(l)];
    for (const auto& axis : uniformSphereDirections(10, 4)) {
        // Any rotation taking +Z to `axis` (the function is symmetric about its axis).
        const glm::dvec3 z(0, 0, 1);
        const glm::dvec3 k = glm::cross(z, axis);
        const double angle = std::acos(std::clamp(glm::dot(z, axis), -1.0, 1.0));
        const glm::dmat3 R = glm::length(k) > 1e-12 ? rotationAboutAxis(k, angle) : glm::dmat3(1.0);
        const auto general = ShRotation(R, kOrder).apply(full);
        const auto fast = rotateZonal(zonal, axis);
        for (std::size_t i = 0; i < full.size(); ++i) EXPECT_NEAR(fast[i], general[i], kTol) << i;
    }
}

// The Euler-angle path against the band matrices, for random rotations, the gimbal cases
// (β = 0 and β = π) and near them, at orders 1 to 16. kTol: both are exact; rounding grows
// with the band (1e-13 measured at order 16).
TEST(Rotation, ZyzRotatorMatchesShRotation) {
    constexpr double kTol = 1e-11;
    std::vector<glm::dmat3> rotations{glm::dmat3(1.0), rotationAboutAxis({0, 0, 1}, 0.7), rotationAboutAxis({1, 0, 0}, kPi),
                                      rotationAboutAxis({0, 1, 0}, kPi) * rotationAboutAxis({0, 0, 1}, 0.3),
                                      rotationAboutAxis({1, 0, 0}, 1e-9), rotationAboutAxis({0.6, 0.8, 0}, kPi - 1e-9), kSomeRotation};
    for (const glm::dvec3& axis : uniformSphereDirections(8, 5)) rotations.push_back(rotationAboutAxis(axis, 2.0 + glm::dot(axis, {1, 2, 3})));
    for (int order : {1, 2, 4, 6, 16}) {
        const ZyzRotator fast(order);
        std::vector<double> f(std::size_t(order * order)), got(f.size());
        for (std::size_t i = 0; i < f.size(); ++i) f[i] = std::sin(1.0 + 3.7 * double(i));
        for (const glm::dmat3& R : rotations) {
            fast.apply(R, f, got);
            const std::vector<double> want = ShRotation(R, order).apply(f);
            for (std::size_t i = 0; i < f.size(); ++i) EXPECT_NEAR(got[i], want[i], kTol) << "order " << order << " i " << i;
        }
    }
    EXPECT_THROW(ZyzRotator(17), InvalidArgument);
}

TEST(Rotation, BadInputsThrow) {
    EXPECT_THROW(ShRotation(glm::dmat3(2.0), 3), InvalidArgument);
    glm::dmat3 mirror(1.0);
    mirror[0][0] = -1.0;
    EXPECT_THROW(ShRotation(mirror, 3), InvalidArgument);
    EXPECT_THROW(ShRotation(glm::dmat3(1.0), 0), InvalidArgument);
    const ShRotation rot(glm::dmat3(1.0), 3);
    std::vector<double> sixteen(16), five(5);
    EXPECT_THROW(rot.apply(sixteen), InvalidArgument);
    EXPECT_THROW(rot.apply(five), InvalidArgument);
}
