// Windowing: the Hanning and Lanczos weights, and the non-negative window on a ringing
// bright small source.
#include "sh_test_util.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/projection.h>
#include <nimbus/sh/rotation.h>
#include <nimbus/sh/windowing.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <cstdio>

using namespace nimbus;
using namespace nimbus::sh;

namespace {

// A small bright cap (half-angle 5°, radiance 1000) about `axis`, closed-form SH:
// c_l,0 = √((2l+1)/4π) · 2π ∫_cosα^1 P_l, rotated to `axis`.
RadianceSH brightCap(int order, const glm::dvec3& axis) {
    const double x = std::cos(5.0 * kPi / 180.0);
    std::vector<double> zonal(static_cast<std::size_t>(order));
    for (int l = 0; l < order; ++l) {
        const double integral =
            l == 0 ? 1.0 - x : (test::legendre(l - 1, x) - test::legendre(l + 1, x)) / (2.0 * l + 1.0);
        zonal[std::size_t(l)] = 1000.0 * std::sqrt((2.0 * l + 1.0) / (4.0 * kPi)) * 2.0 * kPi * integral;
    }
    const auto c = rotateZonal(zonal, axis);
    RadianceSH sh(order);
    for (std::size_t i = 0; i < sh.size(); ++i) sh[i] = glm::dvec3(c[i]);
    return sh;
}
} // namespace

TEST(Windowing, WeightsHaveTheirDefinitions) {
    const auto h = windowWeights(WindowKind::Hanning, 4.0, 6);
    EXPECT_DOUBLE_EQ(h[0], 1.0);
    EXPECT_NEAR(h[1], 0.5 * (1 + std::cos(kPi / 4)), 1e-15);
    EXPECT_NEAR(h[2], 0.5, 1e-15);
    EXPECT_EQ(h[4], 0.0);
    EXPECT_EQ(h[5], 0.0);
    const auto l = windowWeights(WindowKind::Lanczos, 4.0, 6);
    EXPECT_DOUBLE_EQ(l[0], 1.0);
    EXPECT_NEAR(l[2], std::sin(kPi / 2) / (kPi / 2), 1e-15);
    EXPECT_EQ(l[4], 0.0);
    EXPECT_THROW(windowWeights(WindowKind::Hanning, 0.0, 3), InvalidArgument);
}

TEST(Windowing, NonNegativeWindowRemovesRingingAndKeepsTheMean) {
    const auto test = fibonacciSphere(2000);
    const auto dense = fibonacciSphere(20000);
    for (int order : {3, 5, 8}) {
        const RadianceSH raw = brightCap(order, glm::normalize(glm::dvec3(0.2, 0.9, -0.3)));
        const double rawMin = minimumOnDirections(raw, test).x;
        EXPECT_LT(rawMin, 0.0) << "a 5° cap must ring at order " << order;
        const NonNegativeWindow w = windowNonNegative(raw, test);
        const RadianceSH windowed = applyWindow(raw, w.weights);
        EXPECT_GE(minimumOnDirections(windowed, test).x, 0.0) << order;
        // Between the test directions the minimum may dip, but only by a sliver of the
        // ringing removed (the reconstruction is smooth on the scale of the test spacing).
        EXPECT_GE(minimumOnDirections(windowed, dense).x, 0.01 * rawMin) << order;
        EXPECT_EQ(windowed[0].x, raw[0].x) << "the DC term (the mean) must be untouched";
        // What non-negativity costs: the windowed irradiance facing the source against the
        // truth E = Lπ sin²α. Printed, since it is a property of the order, not a defect.
        const glm::dvec3 up = glm::normalize(glm::dvec3(0.2, 0.9, -0.3));
        const double truth = 1000.0 * kPi * std::pow(std::sin(5.0 * kPi / 180.0), 2);
        std::printf("[ measure  ] order %d: lambda %.4g, E(axis) raw %.2f%% windowed %.2f%% of the truth\n", order, w.lambda,
                    100 * irradiance(raw, up).x / truth, 100 * irradiance(windowed, up).x / truth);
        EXPECT_LE(irradiance(windowed, up).x, irradiance(raw, up).x);
        // Minimal: a 10% weaker window rings again.
        const RadianceSH weaker = applyWindow(raw, heatKernelWeights(0.9 * w.lambda, order));
        EXPECT_LT(minimumOnDirections(weaker, test).x, 0.0) << order;
    }
    // Already non-negative input: λ = 0, unchanged.
    RadianceSH flat(4);
    flat[0] = glm::dvec3(1.0);
    EXPECT_EQ(windowNonNegative(flat, test).lambda, 0.0);
    RadianceSH negative(2);
    negative[0] = glm::dvec3(-1.0);
    EXPECT_THROW(windowNonNegative(negative, test), InvalidArgument);
}

TEST(Windowing, HanningReducesRinging) {
    const auto test = fibonacciSphere(4000);
    const RadianceSH raw = brightCap(6, glm::dvec3(0, 0, 1));
    const RadianceSH hann = applyWindow(raw, windowWeights(WindowKind::Hanning, 6.0, 6));
    const RadianceSH lanczos = applyWindow(raw, windowWeights(WindowKind::Lanczos, 6.0, 6));
    EXPECT_GT(minimumOnDirections(hann, test).x, 0.5 * minimumOnDirections(raw, test).x);
    EXPECT_GT(minimumOnDirections(lanczos, test).x, minimumOnDirections(raw, test).x);
}
