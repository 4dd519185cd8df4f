// The reference path tracer: the furnace's closed form, determinism across thread counts,
// and agreement with the cube-map capture in the Cornell box.
#include "scene_fixture.h"
#include "scene_builders.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/reference/path_tracer.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/cubemap.h>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <cstdio>

using namespace nimbus;

namespace {
}

// A closed box of albedo ρ emitting Le: L = Le/(1−ρ) everywhere inside, so E = πLe/(1−ρ)
// at every wall point and c_0 = √(4π) Le/(1−ρ) at every interior point. The estimator is
// unbiased, so it must land within three of its own standard errors.
TEST(Reference, FurnaceConvergesToClosedForm) {
    for (double rho : {0.5, 0.9}) {
        const scene::Scene s = test::furnace(rho, 1.0);
        const scene::RayTracer t(s);
        reference::ReferenceOptions o;
        o.samples = 40000;
        o.seed = 11;
        const reference::IrradianceEstimate e = reference::irradiance(t, {0.3, -1.0, 0.2}, {0, 1, 0}, o);
        const double expected = kPi / (1.0 - rho);
        std::printf("[ measure  ] furnace rho=%.1f: E = %.5f ± %.5f (closed form %.5f)\n", rho, e.mean.x, e.standardError.x, expected);
        EXPECT_NEAR(e.mean.x, expected, 3.0 * e.standardError.x) << "rho " << rho;
        EXPECT_LT(e.standardError.x, 0.02 * expected) << "the estimate must also be precise";
        const reference::RadianceSHEstimate r = reference::radianceSH(t, {0.1, 0.2, -0.4}, 2, o);
        EXPECT_NEAR(r.mean[0].x, std::sqrt(4 * kPi) / (1.0 - rho), 3.0 * r.standardError[0].x) << "rho " << rho;
        for (int i = 1; i < 4; ++i) EXPECT_NEAR(r.mean[std::size_t(i)].x, 0.0, 3.5 * r.standardError[std::size_t(i)].x) << i;
    }
}

// maxBounces bounds the light transport: 0 sees only emission (E = πLe), k sees the first k
// terms of the geometric series, πLe Σ_{j≤k} ρ^j.
TEST(Reference, BounceLimitTruncatesTheSeries) {
    const double rho = 0.5;
    const scene::Scene s = test::furnace(rho, 1.0);
    const scene::RayTracer t(s);
    for (int k : {0, 1, 3}) {
        reference::ReferenceOptions o;
        o.samples = 20000;
        o.maxBounces = k;
        const auto e = reference::irradiance(t, {0.0, -1.0, 0.0}, {0, 1, 0}, o);
        double series = 0.0;
        for (int j = 0; j <= k; ++j) series += std::pow(rho, j);
        EXPECT_NEAR(e.mean.x, kPi * series, 3.0 * e.standardError.x + 1e-12) << "maxBounces " << k;
    }
}

TEST(Reference, DeterministicWhateverTheThreadCount) {
    const scene::Scene s = test::furnace(0.7, 1.0);
    const scene::RayTracer t(s);
    reference::ReferenceOptions o;
    o.samples = 5000;
    o.seed = 3;
    reference::RadianceSHEstimate one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = reference::radianceSH(t, {0.2, 0.1, 0.0}, 3, o);
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = reference::radianceSH(t, {0.2, 0.1, 0.0}, 3, o);
    }
    for (std::size_t i = 0; i < one.mean.size(); ++i) {
        EXPECT_EQ(one.mean[i], two.mean[i]) << i;
        EXPECT_EQ(one.standardError[i], two.standardError[i]) << i;
    }
}

// The Cornell box: the cube-map capture and the reference at the same point must agree for
// the same light transport. Bounds: three of the reference's standard errors plus the
// capture's discretisation bound, (light silhouette perimeter in texels) × (texel solid
// angle) × L_max × max|Y_l|, with the light's rectangle of side a, b at distance d:
// perimeter ≈ 2(a + b)/d / texel angle.
TEST(Reference, CornellBoxCaptureAgreesWithReference) {
    const test::TracedScene traced("cornell_box");
    const scene::RayTracer& t = traced.tracer;
    const glm::dvec3 p(0.278, 0.275, 0.28);
    constexpr int kOrder = 3, kRes = 32, kSuper = 2;
    cubemap::CaptureOptions co;
    co.resolution = kRes;
    co.supersample = kSuper;
    co.seed = 5;
    const sh::CubeProjection table(kOrder, kRes);
    const double texel = kPi / 2 / kRes;
    const double d = 0.548 - p.y;
    const double perimeterTexels = 2.0 * (0.130 + 0.105) / d / texel;
    const double yMax = std::sqrt(5.0 / (4 * kPi));
    const double discretisation = perimeterTexels * texel * texel * 17.0 * yMax;

    // (a) Direct light only: emission-only capture against the reference without bounces.
    const sh::RadianceSH direct = cubemap::probeRadianceSH(t, p, co, table);
    reference::ReferenceOptions ro;
    ro.samples = 400000;
    ro.seed = 9;
    ro.maxBounces = 0;
    const reference::RadianceSHEstimate ref0 = reference::radianceSH(t, p, kOrder, ro);
    for (std::size_t i = 0; i < direct.size(); ++i)
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(direct[i][c], ref0.mean[i][c], 3.0 * ref0.standardError[i][c] + discretisation * (c == 0 ? 1.0 : 0.75))
                << "direct, coefficient " << i << " channel " << c;

    // (b) One bounce: the capture's surfaces reflect albedo/π × their direct irradiance,
    // itself estimated by the reference (no bounces), against the reference with one bounce.
    reference::ReferenceOptions eo;
    eo.samples = 256;
    eo.maxBounces = 0;
    const auto eDirect = [&](const glm::dvec3& x, const glm::dvec3& n) { return reference::irradiance(t, x, n, eo).mean; };
    const sh::RadianceSH bounce1 = cubemap::probeRadianceSH(t, p, cubemap::emissionPlusDiffuse(t, eDirect), co, table);
    ro.maxBounces = 1;
    const reference::RadianceSHEstimate ref1 = reference::radianceSH(t, p, kOrder, ro);
    for (std::size_t i = 0; i < bounce1.size(); ++i) {
        std::printf("[ measure  ] Cornell c%zu red: capture direct %.4f ref %.4f±%.4f | one bounce %.4f ref %.4f±%.4f\n", i,
                    direct[i].x, ref0.mean[i].x, ref0.standardError[i].x, bounce1[i].x, ref1.mean[i].x, ref1.standardError[i].x);
        // The per-texel irradiance estimates carry their own noise (256 samples each,
        // averaged over ~6000 texels into each coefficient): 1% of the DC term covers it.
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(bounce1[i][c], ref1.mean[i][c],
                        3.0 * ref1.standardError[i][c] + discretisation * (c == 0 ? 1.0 : 0.75) + 0.01 * ref1.mean[0][c])
                << "one bounce, coefficient " << i << " channel " << c;
    }
}

// What a thin medium scatters towards the eye (reference::inScattering), against closed forms:
// under a uniform environment of radiance L the phase integrates to one, so S = L for any g
// (every path sees L: the estimate is exact); lit by a directional delta light alone,
// S = E p_HG(ω_l · v) (next-event estimation alone: exact too).
TEST(Reference, InScatteringClosedForms) {
    reference::ReferenceOptions o;
    o.samples = 4096;
    const glm::dvec3 v = glm::normalize(glm::dvec3(0.3, -0.2, 1.0));
    scene::Scene sky;
    sky.environment.type = scene::EnvironmentType::Constant;
    sky.environment.radiance = {1.0, 0.5, 0.25};
    const scene::RayTracer skyTracer(sky);
    scene::Scene sun;
    scene::Light l;
    l.type = scene::LightType::Directional;
    l.name = "sun";
    l.direction = glm::normalize(glm::dvec3(0.4, -1.0, -0.3));
    l.irradiance = {3.0, 2.0, 1.0};
    sun.lights.push_back(l);
    const scene::RayTracer sunTracer(sun);
    for (const double g : {-0.3, 0.0, 0.5, 0.85}) {
        const reference::IrradianceEstimate a = reference::inScattering(skyTracer, {0.1, 0.2, 0.3}, v, g, o);
        EXPECT_NEAR(a.mean.x, 1.0, 1e-12) << g;
        EXPECT_NEAR(a.mean.z, 0.25, 1e-12) << g;
        const reference::IrradianceEstimate b = reference::inScattering(sunTracer, {0.1, 0.2, 0.3}, v, g, o);
        const double mu = glm::dot(-l.direction, v), d = 1.0 + g * g - 2.0 * g * mu;
        EXPECT_NEAR(b.mean.x, 3.0 * (1.0 - g * g) / (4.0 * kPi * d * std::sqrt(d)), 1e-12) << g;
    }
    EXPECT_THROW(reference::inScattering(skyTracer, {0, 0, 0}, v, 1.0, o), InvalidArgument);
    EXPECT_THROW(reference::inScattering(skyTracer, {0, 0, 0}, glm::dvec3(0.0), 0.5, o), InvalidArgument);
}
