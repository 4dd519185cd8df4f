// Convolution with zonal kernels: Ramamoorthi–Hanrahan's Â_l, uniform sky, a directional
// light against the closed form, and the spherical cap's zonal harmonics at every order.
#include "sh_test_util.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/cubemap.h>
#include <nimbus/sh/projection.h>
#include <nimbus/sh/rotation.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>

using namespace nimbus;
using namespace nimbus::sh;

namespace {

// Ramamoorthi & Hanrahan 2001, eq. 8, with factorials through lgamma (fine to l = 60).
double rhClosedForm(int l) {
    if (l == 0) return kPi;
    if (l == 1) return 2.0 * kPi / 3.0;
    if (l % 2 == 1) return 0.0;
    const double sign = ((l / 2 - 1) % 2 == 0) ? 1.0 : -1.0;
    const double logRatio = std::lgamma(l + 1.0) - l * std::log(2.0) - 2.0 * std::lgamma(l / 2 + 1.0);
    return 2.0 * kPi * sign / ((l + 2.0) * (l - 1.0)) * std::exp(logRatio);
}

// Funk–Hecke by Gauss–Legendre on [0, 1] (exact for the polynomial t^s P_l(t), s integer).
double funkHecke(double s, int l, double norm) {
    std::vector<double> x, w;
    gaussLegendre(64, x, w);
    double sum = 0.0;
    for (std::size_t k = 0; k < x.size(); ++k) {
        const double t = 0.5 * (x[k] + 1.0);
        sum += 0.5 * w[k] * std::pow(t, s) * test::legendre(l, t);
    }
    return 2.0 * kPi * norm * sum;
}

// Closed form of the cap of half-angle α about +Z: c_l,0 = √((2l+1)/4π) · 2π ∫_cosα^1 P_l,
// with ∫_x^1 P_l = (P_l−1(x) − P_l+1(x))/(2l+1) for l ≥ 1 and 1 − x for l = 0.
std::vector<double> capZonal(int order, double alpha) {
    std::vector<double> z(static_cast<std::size_t>(order));
    const double x = std::cos(alpha);
    for (int l = 0; l < order; ++l) {
        const double integral = l == 0 ? 1.0 - x : (test::legendre(l - 1, x) - test::legendre(l + 1, x)) / (2.0 * l + 1.0);
        z[std::size_t(l)] = std::sqrt((2.0 * l + 1.0) / (4.0 * kPi)) * 2.0 * kPi * integral;
    }
    return z;
}
} // namespace

TEST(Convolution, ClampedCosineMatchesRamamoorthiHanrahan) {
    // Both sides are products of a few dozen well-conditioned factors.
    constexpr double kRel = 1e-12;
    EXPECT_NEAR(clampedCosineCoefficient(0), kPi, 1e-15);
    EXPECT_NEAR(clampedCosineCoefficient(1), 2.0 * kPi / 3.0, 1e-15);
    EXPECT_NEAR(clampedCosineCoefficient(2), kPi / 4.0, 1e-15);
    EXPECT_NEAR(clampedCosineCoefficient(4), -kPi / 24.0, 1e-15);
    for (int l = 0; l <= 60; ++l) {
        const double a = clampedCosineCoefficient(l), b = rhClosedForm(l);
        if (l % 2 == 1 && l > 1) {
            EXPECT_EQ(a, 0.0) << "odd band " << l << " must be exactly zero";
        } else {
            EXPECT_NEAR(a, b, kRel * std::abs(b)) << "l=" << l;
        }
        if (l <= 40) {
            EXPECT_NEAR(a, funkHecke(1.0, l, 1.0), 1e-12) << "Funk-Hecke l=" << l;
        }
    }
}

TEST(Convolution, PhongLobeIsNormalisedAndMatchesQuadrature) {
    for (double s : {0.0, 1.0, 4.0, 16.0, 64.0}) {
        EXPECT_NEAR(phongLobeCoefficient(s, 0), 1.0, 1e-14) << "s=" << s;
        for (int l = 1; l <= 12; ++l)
            EXPECT_NEAR(phongLobeCoefficient(s, l), funkHecke(s, l, (s + 1.0) / (2.0 * kPi)), 1e-12) << s << " " << l;
    }
    // As the exponent grows the lobe tends to a delta: Λ_l → 1.
    EXPECT_NEAR(phongLobeCoefficient(1e6, 4), 1.0, 1e-4);
}

TEST(Convolution, UniformSkyGivesPiL) {
    // E = π L for a uniform sky at every normal, to rounding.
    constexpr double kTol = 1e-12;
    const glm::dvec3 L(0.7, 1.3, 2.0);
    for (int order : {1, 3, 5, 9}) {
        const RadianceSH sh = projectQuadrature(order, [&](const glm::dvec3&) { return L; }, order + 1);
        for (const auto& n : uniformSphereDirections(50, 3)) {
            const glm::dvec3 e = irradiance(sh, n);
            for (int c = 0; c < 3; ++c) EXPECT_NEAR(e[c], kPi * L[c], kTol * kPi * L[c]);
        }
    }
}

// A directional light of irradiance E0 from d has radiance SH c_i = E0 Y_i(d). Its
// irradiance through the SH pipeline must equal the closed-form zonal series
// E0 Σ_l Â_l (2l+1)/(4π) P_l(n·d) (addition theorem), and at order 3 the known L2 error of
// the clamped cosine: f(t) = 3/32 + t/2 + 15t²/32 against max(0, t).
TEST(Convolution, DirectionalLightAgainstClosedForm) {
    constexpr double kTol = 1e-12;
    const double E0 = 3.0;
    const glm::dvec3 d = glm::normalize(glm::dvec3(0.3, 0.8, -0.5));
    for (int order : {2, 3, 5, 9, 17}) {
        RadianceSH sh(order);
        const auto y = evalBasis(order, d);
        for (std::size_t i = 0; i < y.size(); ++i) sh[i] = glm::dvec3(E0 * y[i]);
        for (const auto& n : uniformSphereDirections(100, 8)) {
            const double t = glm::dot(n, d);
            double series = 0.0;
            for (int l = 0; l < order; ++l) series += clampedCosineCoefficient(l) * (2.0 * l + 1.0) / (4.0 * kPi) * test::legendre(l, t);
            EXPECT_NEAR(irradiance(sh, n).x, E0 * series, kTol * E0) << "order " << order;
            if (order == 3) {
                EXPECT_NEAR(series, 3.0 / 32.0 + t / 2.0 + 15.0 * t * t / 32.0, 1e-14);
                // The L2 clamped cosine's worst error is 3/32 E0, at grazing incidence (t = 0).
                EXPECT_LE(std::abs(series - std::max(0.0, t)), 3.0 / 32.0 + 1e-14);
            }
        }
    }
}

TEST(Convolution, SphericalCapZonalHarmonicsAtEveryOrder) {
    const double alpha = 0.6;
    for (int order = 1; order <= kMaxTestedOrder; ++order) {
        const auto zonal = capZonal(order, alpha);
        // Numerical projection of the cap indicator: Gauss–Legendre in z over [cos α, 1]
        // (exact for the polynomial Y_l,0) and uniform φ (exact for m = 0 and zero for m ≠ 0).
        std::vector<double> x, w;
        gaussLegendre(order + 2, x, w);
        const double z0 = std::cos(alpha);
        for (int l = 0; l < order; ++l) {
            double integral = 0.0;
            for (std::size_t k = 0; k < x.size(); ++k) {
                const double z = z0 + (1.0 - z0) * 0.5 * (x[k] + 1.0);
                integral += 0.5 * (1.0 - z0) * w[k] * evalBasis(l, 0, glm::dvec3(std::sqrt(1 - z * z), 0, z));
            }
            // Rounding in the Legendre recurrences at l ≤ 31.
            EXPECT_NEAR(zonal[std::size_t(l)], 2.0 * kPi * integral, 1e-12) << "order " << order << " l=" << l;
        }
    }
    // The closed form also matches a 6×256² cube-map projection of a cap about +Y (a
    // rotated zonal harmonic), to the cube map's edge discretisation: only texels the cap
    // boundary crosses are wrong, ≈ (perimeter/texel size) texels of solid angle
    // (π/2/256)², which bounds the error by 1e-2 at order 8.
    constexpr int kOrder = 8;
    constexpr double kCubeEdge = 1e-2;
    const int r = 256;
    CubeMapImage cube{r, std::vector<float>(std::size_t(6) * r * r * 3)};
    const glm::dvec3 axis(0, 1, 0);
    for (int f = 0; f < 6; ++f)
        for (int j = 0; j < r; ++j)
            for (int i = 0; i < r; ++i) {
                const float v = glm::dot(cubeTexelDirection(CubeFace(f), i, j, r), axis) >= std::cos(alpha) ? 1.0f : 0.0f;
                float* t = cube.texel(CubeFace(f), i, j);
                t[0] = t[1] = t[2] = v;
            }
    const RadianceSH projected = CubeProjection(kOrder, r).project(cube.view());
    const auto expected = rotateZonal(capZonal(kOrder, alpha), axis);
    for (std::size_t i = 0; i < expected.size(); ++i) EXPECT_NEAR(projected[i].x, expected[i], kCubeEdge) << i;
}

TEST(Convolution, BadInputsThrow) {
    EXPECT_THROW(clampedPowerLegendreMoment(-2.0, 1), InvalidArgument);
    EXPECT_THROW(clampedPowerLegendreMoment(1.0, -1), InvalidArgument);
    EXPECT_THROW(phongLobeCoefficient(-1.0, 2), InvalidArgument);
}
