// Cube-map capture and analytic lights against closed forms: a uniform sky, an occluding
// sphere, directional and point lights, and back-face detection.
#include "scene_fixture.h"
#include "sh_test_util.h"
#include "scene_builders.h"
#include "test_data.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/image/image.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/projection.h>
#include <nimbus/sh/rotation.h>
#include <nimbus/sh/windowing.h>

#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <cstdio>
#include <memory>

using namespace nimbus;
using test::capSH;
using test::legendre;

namespace {

sh::RadianceSH capture(const scene::RayTracer& t, const glm::dvec3& p, int order, int res, int super = 1) {
    cubemap::CaptureOptions o;
    o.resolution = res;
    o.supersample = super;
    o.seed = 7;
    return cubemap::probeRadianceSH(t, p, o, sh::CubeProjection(order, res));
}

} // namespace

// No geometry under a uniform sky L: the SH is exactly the constant L√(4π) (to the float
// rounding of the projection table, 1e-6 relative) and E = πL at every normal.
TEST(Capture, UniformEnvironmentIsExactlyConstant) {
    scene::Scene s;
    s.environment.type = scene::EnvironmentType::Constant;
    s.environment.radiance = {0.5, 1.0, 2.0};
    const scene::RayTracer t(s);
    for (int order : {1, 3, 5, 8}) {
        const sh::RadianceSH c = capture(t, {0.3, -2.0, 5.0}, order, 16);
        for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(c[0][ch], s.environment.radiance[ch] * std::sqrt(4 * kPi), 1e-5);
        // Exact texel integrals make every higher weight sum to ∫ Y_i = 0: only float
        // rounding of the weights and sums remains.
        for (std::size_t i = 1; i < c.size(); ++i) EXPECT_NEAR(glm::length(c[i]), 0.0, 2e-6) << "order " << order << " i=" << i;
        for (const auto& n : sh::fibonacciSphere(64)) {
            const glm::dvec3 e = sh::irradiance(c, n);
            for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(e[ch], kPi * s.environment.radiance[ch], 1e-5 * kPi * 2.0);
        }
    }
}

// A black sphere of radius 1 at distance 2 under a uniform sky of radiance 1: the visibility
// is 1 minus a cap of half-angle 30°, whose SH is closed-form (rotated zonal harmonics).
// Only texels the silhouette crosses are wrong, so the error is bounded by (silhouette
// perimeter in texels) × (texel solid angle) × max|Y_l| ≤ 2π sin α / (π/2R) · (π/2R)² ·
// √((2l+1)/4π), and must shrink as R grows.
TEST(Capture, OccludingSphereMatchesClosedFormAndConverges) {
    scene::Scene s;
    s.environment.type = scene::EnvironmentType::Constant;
    s.environment.radiance = glm::dvec3(1.0);
    scene::Light occluder; // an exact Embree sphere with zero radiance: a black occluder
    occluder.type = scene::LightType::Sphere;
    const glm::dvec3 axis = glm::normalize(glm::dvec3(0.3, 0.8, -0.52));
    occluder.center = 2.0 * axis;
    occluder.radius = 1.0;
    s.lights.push_back(occluder);
    const scene::RayTracer t(s);
    const double alpha = std::asin(0.5);
    for (int order = 2; order <= 8; ++order) {
        std::vector<double> expected = capSH(order, axis, alpha);
        for (double& v : expected) v = -v;
        expected[0] += std::sqrt(4 * kPi);
        double previous = 1e9;
        for (int res : {8, 16, 32, 64}) {
            const sh::RadianceSH c = capture(t, glm::dvec3(0.0), order, res);
            double worst = 0.0;
            for (std::size_t i = 0; i < c.size(); ++i) worst = std::max(worst, std::abs(c[i].x - expected[i]));
            const double texel = kPi / 2 / res;
            const double bound = 2 * kPi * std::sin(alpha) / texel * texel * texel * std::sqrt((2.0 * order - 1.0) / (4 * kPi));
            EXPECT_LE(worst, bound) << "order " << order << " R=" << res;
            if (res >= 16) {
                EXPECT_LT(worst, previous) << "order " << order << " R=" << res << ": error must shrink";
            }
            if (order == 8) std::printf("[ measure  ] occluding sphere, order 8, 6x%dx%d: max coefficient error %.2e (bound %.2e)\n", res, res, worst, bound);
            previous = worst;
        }
    }
}

// A directional light of irradiance E from d: its SH is exactly E·Y_i(d), so the irradiance
// is the Ramamoorthi–Hanrahan series E Σ Â_l (2l+1)/(4π) P_l(n·d); an angular diameter gives
// a disc whose irradiance facing it is E (at high order), and an occluder removes it.
TEST(Capture, DirectionalLightAgainstClosedForm) {
    scene::Scene s;
    scene::Light sun;
    sun.type = scene::LightType::Directional;
    sun.direction = glm::normalize(glm::dvec3(-0.3, -0.9, 0.2));
    sun.irradiance = {3.0, 2.0, 1.0};
    s.lights.push_back(sun);
    const scene::RayTracer t(s);
    const glm::dvec3 toSun = -sun.direction;
    for (int order : {2, 3, 5}) {
        const sh::RadianceSH c = capture(t, glm::dvec3(0.0), order, 8);
        const auto y = sh::evalBasis(order, toSun);
        for (std::size_t i = 0; i < c.size(); ++i) EXPECT_NEAR(c[i].x, 3.0 * y[i], 1e-12);
        for (const auto& n : sh::fibonacciSphere(50)) {
            double series = 0.0;
            for (int l = 0; l < order; ++l) series += sh::clampedCosineCoefficient(l) * (2.0 * l + 1.0) / (4 * kPi) * legendre(l, glm::dot(n, toSun));
            EXPECT_NEAR(sh::irradiance(c, n).x, 3.0 * series, 1e-12);
        }
    }
    // A 10° disc has the delta's irradiance up to its blur: at order 16 the two differ by
    // the disc's band attenuation, below 0.2% facing the sun.
    const sh::RadianceSH delta16 = cubemap::analyticLightsSH(t, glm::dvec3(0.0), 16);
    s.lights[0].angularRadius = 5.0 * kPi / 180.0;
    const scene::RayTracer t2(s);
    const sh::RadianceSH disc = cubemap::analyticLightsSH(t2, glm::dvec3(0.0), 16);
    EXPECT_NEAR(sh::irradiance(disc, toSun).x, sh::irradiance(delta16, toSun).x, 0.002 * 3.0);
    // The disc's SH against a stratified numerical projection of the cap.
    const double L = 3.0 / (kPi * std::pow(std::sin(s.lights[0].angularRadius), 2));
    const sh::RadianceSH num = sh::projectStratified(
        4, [&](const glm::dvec3& d) { return glm::dvec3(glm::dot(d, toSun) >= std::cos(s.lights[0].angularRadius) ? L : 0.0); }, 2000, 3);
    for (std::size_t i = 0; i < num.size(); ++i) EXPECT_NEAR(disc[i].x, num[i].x, 0.02 * disc[0].x) << i;
    // Blocked by a box between the point and the sun: nothing arrives.
    s.materials.push_back(test::material("black", glm::dvec3(0.0)));
    s.meshes.push_back(test::boxMesh(toSun * 2.0 - glm::dvec3(0.5), toSun * 2.0 + glm::dvec3(0.5), false, 0));
    const scene::RayTracer t3(s);
    EXPECT_EQ(cubemap::analyticLightsSH(t3, glm::dvec3(0.0), 3)[0], glm::dvec3(0.0));
}

// A point light of intensity I at distance r contributes exactly (I/r²)·Y_i(ω): the 1/r² law.
TEST(Capture, PointLightFallsOffAsInverseSquare) {
    scene::Scene s;
    scene::Light lamp;
    lamp.type = scene::LightType::Point;
    lamp.intensity = {10.0, 10.0, 10.0};
    s.lights.push_back(lamp);
    const scene::RayTracer t(s);
    const glm::dvec3 dir = glm::normalize(glm::dvec3(1, 2, 3));
    for (double r : {0.5, 1.0, 2.0, 8.0}) {
        const sh::RadianceSH c = cubemap::analyticLightsSH(t, -r * dir, 3); // light at origin, seen along +dir
        const auto y = sh::evalBasis(3, dir);
        for (std::size_t i = 0; i < c.size(); ++i) EXPECT_NEAR(c[i].x, 10.0 / (r * r) * y[i], 1e-12 / (r * r)) << r;
    }
    // A spot light: full inside the inner cone, zero outside the outer, smooth between.
    scene::Light spot = lamp;
    spot.type = scene::LightType::Spot;
    spot.direction = {0, -1, 0};
    spot.innerAngle = 0.2;
    spot.outerAngle = 0.4;
    EXPECT_EQ(spot.spotFalloff({0, -1, 0}), 1.0);
    EXPECT_EQ(spot.spotFalloff(glm::dvec3(std::sin(0.5), -std::cos(0.5), 0)), 0.0);
    const double mid = spot.spotFalloff(glm::dvec3(std::sin(0.3), -std::cos(0.3), 0));
    EXPECT_GT(mid, 0.0);
    EXPECT_LT(mid, 1.0);
}

TEST(Capture, BackFacesAreFoundInsideSolidsOnly) {
    scene::Scene s;
    s.materials.push_back(test::material("grey", glm::dvec3(0.5)));
    s.meshes.push_back(test::boxMesh(glm::dvec3(-1), glm::dvec3(1), false, 0)); // a solid box
    s.environment.type = scene::EnvironmentType::Constant;
    s.environment.radiance = glm::dvec3(1.0);
    const scene::RayTracer t(s);
    cubemap::CaptureOptions o;
    o.resolution = 8;
    const cubemap::Capture inside = cubemap::renderCubeMap(t, glm::dvec3(0.1, 0.2, 0.3), o);
    EXPECT_EQ(inside.backFaceFraction(), 1.0);
    for (float r : inside.red) EXPECT_EQ(r, 0.0f); // the inside of a solid is black
    const cubemap::Capture outside = cubemap::renderCubeMap(t, glm::dvec3(3, 0, 0), o);
    EXPECT_EQ(outside.backFaceFraction(), 0.0);
    // Hit distances: the +X face seen from (3,0,0) along −X is 2 m away at the texel centre.
    const std::size_t t0 = (std::size_t(sh::CubeFace::NegX) * 8 + 3) * 8 + 3;
    const glm::dvec3 d = sh::cubeTexelDirection(sh::CubeFace::NegX, 3, 3, 8);
    EXPECT_NEAR(outside.distance[t0], 2.0 / std::abs(d.x), 1e-5);
    EXPECT_EQ(outside.rays, 6u * 64u);
}

TEST(Capture, BundledCornellBoxHasNoBackFacesInside) {
    const test::TracedScene traced("cornell_box");
    const scene::RayTracer& t = traced.tracer;
    cubemap::CaptureOptions o;
    o.resolution = 16;
    for (const glm::dvec3 p : {glm::dvec3(0.278, 0.275, 0.28), glm::dvec3(0.1, 0.45, 0.5), glm::dvec3(0.45, 0.05, 0.1)}) {
        const cubemap::Capture c = cubemap::renderCubeMap(t, p, o);
        EXPECT_EQ(c.backFaceFraction(), 0.0) << p.x << "," << p.y << "," << p.z;
    }
    // Inside the tall block (x ≈ 0.37, y = 0.1, z ≈ 0.35) every ray meets a back face but
    // those going down: the published blocks have no bottom and stand on the floor, whose
    // front face looks up into them (one face of six, about 1/6 of the texels).
    const cubemap::Capture in = cubemap::renderCubeMap(t, {0.37, 0.1, 0.35}, o);
    EXPECT_GT(in.backFaceFraction(), 0.8);
}

// Queries are safe from many threads at once, and a capture does not depend on which thread
// rendered it (thread-local scratch, per-texel jitter seeds).
TEST(Capture, ConcurrentCapturesMatchSerialOnes) {
    const test::TracedScene traced("cornell_box");
    const scene::RayTracer& t = traced.tracer;
    cubemap::CaptureOptions o;
    o.resolution = 8;
    o.supersample = 2;
    std::vector<glm::dvec3> points;
    for (int i = 0; i < 32; ++i) points.push_back({0.05 + 0.014 * i, 0.03 + 0.015 * i, 0.5 - 0.012 * i});
    std::vector<cubemap::Capture> serial, parallel(points.size());
    for (const auto& p : points) serial.push_back(cubemap::renderCubeMap(t, p, o));
    tbb::parallel_for(std::size_t(0), points.size(), [&](std::size_t i) { parallel[i] = cubemap::renderCubeMap(t, points[i], o); });
    for (std::size_t i = 0; i < points.size(); ++i) {
        EXPECT_EQ(serial[i].red, parallel[i].red) << i;
        EXPECT_EQ(serial[i].distance, parallel[i].distance) << i;
        EXPECT_EQ(serial[i].backFace, parallel[i].backFace) << i;
    }
}

// Note [Prefiltered environment]: a ring of sky 4° high at 20° elevation, narrower than the
// texels of small captures. Point-sampled through texel centres, the ring's power lands in
// whichever texels happen to straddle it: the DC coefficient (the power) is off by more than
// kAliased at R = 8, 16 and 32 (measured −5.1%, +21%, −6.8%). Prefiltered, each texel shows its
// mean, so the DC is the map's own projection (projectLatLong, every pixel) within kPower at
// every R (measured ≤ 0.03%: the prefilter's two samples a pixel cut its edges), and what
// remains is the cube quadrature of a box-filtered signal, Σ_t ∫_t (L − L̄_t)(Y_i − Ȳ_t): the
// irradiance's worst error over 64 normals falls as R grows and is within kAtSixteen at the
// bake's default R = 16 (measured 2.5%; point-sampled 52%). At R = 8 the 11° texels cannot
// place the ring (32% either way), which no per-texel value can fix.
TEST(Capture, PrefilteredEnvironmentIsTheMapsOwnProjection) {
    constexpr double kPower = 1e-3, kAliased = 0.02, kAtSixteen = 0.05;
    auto ring = std::make_shared<image::Image>(512, 256);
    for (int y = 0; y < ring->height; ++y) {
        const double elevation = 90.0 - (y + 0.5) * 180.0 / ring->height;
        for (int x = 0; x < ring->width; ++x) {
            float* p = ring->pixel(x, y);
            const float v = elevation > 20.0 && elevation < 24.0 ? 100.0f : 0.5f;
            p[0] = v, p[1] = 0.8f * v, p[2] = 0.6f * v;
        }
    }
    scene::Scene s;
    s.environment.type = scene::EnvironmentType::Image;
    s.environment.image = ring;
    const scene::RayTracer t(s);
    const sh::RadianceSH exact = sh::projectLatLong(3, sh::RgbImageView{ring->width, ring->height, ring->rgb});
    const auto normals = sh::fibonacciSphere(64);
    auto worstError = [&](const sh::RadianceSH& c) {
        double worst = 0.0;
        for (const auto& n : normals) {
            const double e = sh::irradiance(exact, n).x;
            worst = std::max(worst, std::abs(sh::irradiance(c, n).x - e) / e);
        }
        return worst;
    };
    double previous = 0.0;
    for (int res : {8, 16, 32, 64}) {
        const sh::CubeProjection table(3, res);
        cubemap::CaptureOptions o;
        o.resolution = res;
        const sh::RadianceSH pointSampled = cubemap::probeRadianceSH(t, {0.0, 0.0, 0.0}, o, table);
        const auto texels = cubemap::prefilterEnvironment(s.environment, res);
        ASSERT_TRUE(texels) << res;
        o.environment = texels.get();
        const sh::RadianceSH prefiltered = cubemap::probeRadianceSH(t, {0.0, 0.0, 0.0}, o, table);
        const double worst = worstError(prefiltered);
        std::printf("ring at R = %d: DC point-sampled %+.3f%%, prefiltered %+.5f%%; irradiance worst %.2f%% point-sampled, %.2f%% prefiltered\n", res,
                    100 * (pointSampled[0].x / exact[0].x - 1), 100 * (prefiltered[0].x / exact[0].x - 1), 100 * worstError(pointSampled), 100 * worst);
        for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(prefiltered[0][ch], exact[0][ch], kPower * exact[0][ch]) << res;
        if (res <= 32) {
            EXPECT_GT(std::abs(pointSampled[0].x / exact[0].x - 1), kAliased) << res;
        }
        if (res == 16) {
            EXPECT_LT(worst, kAtSixteen);
        }
        if (res > 16) {
            EXPECT_LT(worst, previous) << res;
        }
        previous = worst;
    }
    // Supersampled, each ray sees its stratum's mean (the table at R × s) and counts by its
    // stratum's solid angle (cubemap::stratumWeights): the DC is the map's projection at R × s,
    // within kPower as at one ray a texel. Equal weights, whose strata differ by up to 30% in
    // solid angle at R = 8, read +2.6% and +2.1% at 2² and 4² rays; point-sampled rays alias
    // on top.
    cubemap::CaptureOptions o;
    o.resolution = 8;
    o.seed = 3;
    for (int super : {2, 4}) {
        o.supersample = super;
        o.environment = nullptr;
        const double pointDC = cubemap::probeRadianceSH(t, {0.0, 0.0, 0.0}, o, sh::CubeProjection(3, 8))[0].x;
        const auto fine = cubemap::prefilterEnvironment(s.environment, 8 * super);
        o.environment = fine.get();
        const double filteredDC = cubemap::probeRadianceSH(t, {0.0, 0.0, 0.0}, o, sh::CubeProjection(3, 8))[0].x;
        std::printf("ring at R = 8, %d² rays a texel: DC point-sampled %+.3f%%, prefiltered %+.3f%%\n", super, 100 * (pointDC / exact[0].x - 1),
                    100 * (filteredDC / exact[0].x - 1));
        EXPECT_LT(std::abs(filteredDC / exact[0].x - 1), kPower) << super;
    }
    // A table of another resolution is refused.
    const auto coarse = cubemap::prefilterEnvironment(s.environment, 8);
    o.environment = coarse.get();
    EXPECT_THROW(cubemap::probeRadianceSH(t, {0.0, 0.0, 0.0}, o, sh::CubeProjection(3, 8)), InvalidArgument);
    // Nothing to prefilter: no environment, a constant one.
    scene::Environment constant;
    constant.type = scene::EnvironmentType::Constant;
    constant.radiance = {1.0, 1.0, 1.0};
    EXPECT_FALSE(cubemap::prefilterEnvironment(constant, 8));
    EXPECT_FALSE(cubemap::prefilterEnvironment(scene::Environment{}, 8));
}
