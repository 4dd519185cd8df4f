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
#include <limits>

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

namespace {

scene::Scene fogScene(const glm::dvec3& lo, const glm::dvec3& hi, double density, glm::dvec3 albedo, double g) {
    scene::Scene s;
    scene::Medium m;
    m.name = "fog";
    m.lo = lo;
    m.hi = hi;
    m.density = density;
    m.albedo = albedo;
    m.g = g;
    s.media.push_back(m);
    return s;
}

// Unbiased estimates are held to this many of their own standard errors: a two-sided 4σ
// band misses a correct estimator once in about 16,000 draws.
constexpr double kSigmas = 4.0;

} // namespace

// A white furnace for media: a conservative medium (albedo 1) under a uniform environment L
// neither absorbs nor emits, so the radiance is L everywhere and in every direction, and what
// the medium adds along a ray is exactly L (1 − T), for any density and any phase. From thin
// (τ = 0.1 across) to thick (τ = 8, a few tens of scatterings a path), forward and backward.
TEST(Reference, MediumWhiteFurnace) {
    reference::ReferenceOptions o;
    o.samples = 16384;
    o.seed = 5;
    const glm::dvec3 L(1.0, 0.5, 0.25);
    for (const double tau : {0.1, 1.0, 8.0})
        for (const double g : {0.0, 0.85, -0.5}) {
            scene::Scene s = fogScene({-1, -1, -1}, {1, 1, 1}, tau / 2.0, glm::dvec3(1.0), g);
            s.environment.type = scene::EnvironmentType::Constant;
            s.environment.radiance = L;
            const scene::RayTracer t(s);
            const glm::dvec3 eye(-3.0, 0.1, 0.2), v(1.0, 0.0, 0.0);
            const reference::MediumEstimate e = reference::mediumRadiance(t, eye, v, std::numeric_limits<double>::infinity(), o);
            EXPECT_NEAR(e.transmittance, std::exp(-tau), 1e-12);
            const glm::dvec3 expected = L * (1.0 - e.transmittance);
            std::printf("[ measure  ] white furnace tau=%.1f g=%+.2f: %.5f ± %.5f (closed form %.5f)\n", tau, g, e.mean.x, e.standardError.x,
                        expected.x);
            for (int c = 0; c < 3; ++c) EXPECT_NEAR(e.mean[c], expected[c], kSigmas * e.standardError[c] + 1e-12) << tau << " " << g;
            EXPECT_LT(e.standardError.x, 0.03 * expected.x) << "the estimate must also be precise";
        }
}

// The white furnace through a heterogeneous medium (a grid of random extinctions, a fifth of
// its voxels empty, up to 3/m on 0.3 m voxels): free flights inverted voxel by voxel must keep
// the closed form L (1 − T) on rays through it, T exact.
TEST(Reference, MediumWhiteFurnaceInAGrid) {
    reference::ReferenceOptions o;
    o.samples = 16384;
    o.seed = 9;
    scene::Scene s;
    s.media.push_back(test::randomGridMedium(3));
    s.media[0].albedo = glm::dvec3(1.0);
    s.media[0].g = 0.6;
    s.environment.type = scene::EnvironmentType::Constant;
    s.environment.radiance = glm::dvec3(1.0, 0.5, 0.25);
    const scene::RayTracer t(s);
    const glm::dvec3 centre = 0.5 * (s.media[0].lo + s.media[0].hi);
    for (const glm::dvec3& v : {glm::dvec3(1, 0, 0), glm::normalize(glm::dvec3(0.3, 0.5, 0.8))}) {
        const reference::MediumEstimate e = reference::mediumRadiance(t, centre - 3.0 * v, v, std::numeric_limits<double>::infinity(), o);
        EXPECT_NEAR(e.transmittance, std::exp(-scene::MediumRay(s.media, centre - 3.0 * v, v).opticalDepth()), 1e-12);
        EXPECT_LT(e.transmittance, 0.9) << "the ray must cross the grid's fog";
        std::printf("[ measure  ] white furnace in a grid: %.5f ± %.5f (closed form %.5f)\n", e.mean.x, e.standardError.x, 1.0 - e.transmittance);
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(e.mean[c], s.environment.radiance[c] * (1.0 - e.transmittance), kSigmas * e.standardError[c] + 1e-12) << c;
    }
}

// Shadows through fog: at the centre of a wide absorbing slab (albedo 0) of half-thickness h,
// a uniform sky gives E = 2πL ∫₀¹ μ e^{−σh/μ} dμ (= 2πL E₃(σh)), against πL without the slab;
// with options.media = false (as the bake measures itself) the slab is not there.
TEST(Reference, AbsorbingSlabAttenuatesTheSky) {
    const double h = 0.5;
    reference::ReferenceOptions o;
    o.samples = 32768;
    for (const double sigma : {0.2, 2.0}) {
        scene::Scene s = fogScene({-1e5, -h, -1e5}, {1e5, h, 1e5}, sigma, glm::dvec3(0.0), 0.0);
        s.environment.type = scene::EnvironmentType::Constant;
        s.environment.radiance = glm::dvec3(1.0);
        const scene::RayTracer t(s);
        // ∫₀¹ μ e^{−σh/μ} dμ by the midpoint rule on 20,000 steps (the integrand is smooth).
        double integral = 0.0;
        const int n = 20000;
        for (int i = 0; i < n; ++i) {
            const double mu = (i + 0.5) / n;
            integral += mu * std::exp(-sigma * h / mu) / n;
        }
        const double expected = 2.0 * kPi * integral;
        const reference::IrradianceEstimate e = reference::irradiance(t, {0, 0, 0}, {0, 1, 0}, o);
        std::printf("[ measure  ] absorbing slab sigma*h=%.1f: E = %.5f ± %.5f (closed form %.5f)\n", sigma * h, e.mean.x, e.standardError.x,
                    expected);
        EXPECT_NEAR(e.mean.x, expected, kSigmas * e.standardError.x) << sigma;
        reference::ReferenceOptions ignore = o;
        ignore.media = false;
        EXPECT_NEAR(reference::irradiance(t, {0, 0, 0}, {0, 1, 0}, ignore).mean.x, kPi, 1e-9) << sigma;
    }
}

// Single scattering of the sun, in closed form: in a wide slab 0 ≤ y ≤ H under a sun shining
// straight down, a view ray from y₀ with direction v (v_y > 0) sees, with one scattering
// (maxBounces 0), σ_s p_HG(−v·down) E e^{−σ(H−y₀)} (1 − e^{−k d})/k, k = σ(1 − v_y): the
// sun's path shortens as the ray climbs. Every shadow ray goes through the fog.
TEST(Reference, MediumSingleScatteringOfTheSun) {
    const double H = 2.0, sigma = 0.3, y0 = 0.2, d = 2.5, g = 0.6;
    const glm::dvec3 albedo(0.8, 0.5, 0.2), E(3.0, 2.0, 1.0);
    scene::Scene s = fogScene({-1e5, 0.0, -1e5}, {1e5, H, 1e5}, sigma, albedo, g);
    scene::Light sun;
    sun.type = scene::LightType::Directional;
    sun.direction = {0.0, -1.0, 0.0};
    sun.irradiance = E;
    s.lights.push_back(sun);
    const scene::RayTracer t(s);
    reference::ReferenceOptions o;
    o.samples = 16384;
    o.maxBounces = 0;
    const glm::dvec3 v(0.8, 0.6, 0.0);
    const reference::MediumEstimate e = reference::mediumRadiance(t, {0.0, y0, 0.0}, v, d, o);
    const double mu = glm::dot(glm::dvec3(0, 1, 0), v), q = 1.0 + g * g - 2.0 * g * mu;
    const double phase = (1.0 - g * g) / (4.0 * kPi * q * std::sqrt(q));
    const double k = sigma * (1.0 - v.y);
    const glm::dvec3 expected = sigma * albedo * phase * E * std::exp(-sigma * (H - y0)) * (-std::expm1(-k * d)) / k;
    std::printf("[ measure  ] single scattering: %.6f ± %.6f (closed form %.6f)\n", e.mean.x, e.standardError.x, expected.x);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(e.mean[c], expected[c], kSigmas * e.standardError[c] + 1e-12) << c;
    EXPECT_LT(e.standardError.x, 0.02 * expected.x);
    EXPECT_NEAR(e.transmittance, std::exp(-sigma * d), 1e-12);
    // Bit-identical for any thread count.
    reference::MediumEstimate one;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = reference::mediumRadiance(t, {0.0, y0, 0.0}, v, d, o);
    }
    EXPECT_EQ(one.mean, e.mean);
    EXPECT_THROW(reference::mediumRadiance(t, {0, 0, 0}, glm::dvec3(0.0), 1.0, o), InvalidArgument);
    EXPECT_THROW(reference::mediumRadiance(t, {0, 0, 0}, v, -1.0, o), InvalidArgument);
    EXPECT_THROW(reference::radianceSH(t, {0, 1, 0}, 2, o), InvalidArgument) << "its delta lights ignore media";
}
