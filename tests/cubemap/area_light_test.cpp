// The directly seen area lights' SH (cubemap::areaLightsSH) against closed forms and slow
// references: a sphere light is a cap, a rectangle's solid angle and vector irradiance are
// Lambert's, its higher bands are a brute-force quadrature over its surface, an occluder
// shadows it as a very fine capture does, and at R = 16 it beats the capture's own light
// texels at R = 64 under the Cornell box's light.
#include "scene_fixture.h"
#include "sh_test_util.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/cubemap.h>
#include <nimbus/sh/projection.h>
#include <nimbus/sh/rotation.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

using namespace nimbus;
using test::capSH;

namespace {

scene::Light rectLight(glm::dvec3 corner, glm::dvec3 u, glm::dvec3 v, double radiance) {
    scene::Light l;
    l.type = scene::LightType::Rect;
    l.corner = corner;
    l.edgeU = u;
    l.edgeV = v;
    l.radiance = glm::dvec3(radiance);
    return l;
}

sh::RadianceSH sampled(const scene::RayTracer& t, const glm::dvec3& p, int order, int perAxis, std::uint64_t seed = 3) {
    SplitMix64 rng(seed);
    return cubemap::areaLightsSH(t, p, order, perAxis, rng);
}

// ∫ L Y_i(ω) dω over a parallelogram by the midpoint rule on an M×M grid of its surface
// (dω = cos θ_l dA / r²): slow, independent of the spherical-rectangle mapping.
std::vector<double> quadratureSH(const scene::Light& l, const glm::dvec3& p, int order, int m) {
    const std::size_t n = std::size_t(order * order);
    std::vector<double> out(n, 0.0), y(n);
    const glm::dvec3 cr = glm::cross(l.edgeU, l.edgeV);
    const double area = glm::length(cr);
    const glm::dvec3 nl = cr / area;
    for (int a = 0; a < m; ++a)
        for (int b = 0; b < m; ++b) {
            const glm::dvec3 q = l.corner + (a + 0.5) / m * l.edgeU + (b + 0.5) / m * l.edgeV;
            const glm::dvec3 d = q - p;
            const double r2 = glm::dot(d, d);
            const glm::dvec3 w = d / std::sqrt(r2);
            const double dOmega = area / (double(m) * m) * std::abs(glm::dot(nl, w)) / r2;
            sh::evalBasis(order, w, y);
            for (std::size_t i = 0; i < n; ++i) out[i] += l.radiance.x * dOmega * y[i];
        }
    return out;
}

// Lambert (1760): ∫ω dω over a polygon seen from p is ½ Σ θ_i û_i, θ_i the angle between
// consecutive vertex directions and û_i the unit normal of their great circle.
glm::dvec3 vectorIrradiance(const std::vector<glm::dvec3>& vertices, const glm::dvec3& p) {
    glm::dvec3 phi(0.0), centre(0.0);
    for (std::size_t i = 0; i < vertices.size(); ++i) {
        const glm::dvec3 a = glm::normalize(vertices[i] - p), b = glm::normalize(vertices[(i + 1) % vertices.size()] - p);
        phi += 0.5 * std::acos(std::clamp(glm::dot(a, b), -1.0, 1.0)) * glm::normalize(glm::cross(a, b));
        centre += vertices[i] - p;
    }
    return glm::dot(phi, centre) >= 0.0 ? phi : -phi; // the winding's sign is a convention
}

} // namespace

// A sphere light of radiance L and angular radius α, nothing in between: its SH is L times
// the closed-form cap's. Jittered strata of a smooth integrand converge as 1/N = 1/m²
// (16× from m = 4 to 16, RMS); plain Monte Carlo would give 4×: the error must fall at least
// 6×, which only stratification gives. At m = 16 every coefficient up to order 8 is within
// 2% of the DC coefficient (measured 0.3% at order 2, 1.3% at order 8: high bands oscillate
// within a stratum).
TEST(AreaLights, SphereLightIsItsCap) {
    scene::Scene s;
    scene::Light l;
    l.type = scene::LightType::Sphere;
    const glm::dvec3 axis = glm::normalize(glm::dvec3(0.2, 0.9, -0.4));
    l.center = 3.0 * axis;
    l.radius = 1.2;
    l.radiance = glm::dvec3(5.0);
    s.lights.push_back(l);
    const scene::RayTracer t(s);
    const double alpha = std::asin(l.radius / 3.0);
    for (int order : {2, 3, 6, 8}) {
        const std::vector<double> cap = capSH(order, axis, alpha);
        double err4 = 0.0, err16 = 0.0;
        for (int m : {4, 16}) {
            const sh::RadianceSH c = sampled(t, glm::dvec3(0.0), order, m);
            double worst = 0.0;
            for (std::size_t i = 0; i < c.size(); ++i) worst = std::max(worst, std::abs(c[i].x - 5.0 * cap[i]));
            (m == 4 ? err4 : err16) = worst;
        }
        const double scale = 5.0 * cap[0];
        EXPECT_LE(err16, 2e-2 * scale) << "order " << order;
        EXPECT_LE(err16, err4 / 6.0) << "order " << order << ": must converge faster than plain Monte Carlo";
        std::printf("[ measure  ] sphere light, order %d: max coefficient error %.2e at 4^2, %.2e at 16^2 samples\n", order, err4 / scale,
                    err16 / scale);
    }
    // Inside the sphere, or behind a one-sided rect: nothing.
    EXPECT_EQ(sampled(t, l.center, 3, 4)[0], glm::dvec3(0.0));
}

// A rectangle a×b seen from a point above its corner at height d subtends
// Ω = atan(ab / (d√(a²+b²+d²))); uniform in solid angle, the DC coefficient is exactly
// L·Ω·Y_00 (to rounding, 1e-12). Band 1 is linear in ω, so it is Lambert's vector irradiance
// (closed form, 1e-3 relative: the jittered strata's error at 16²). Higher bands match a
// 2000² midpoint quadrature of the surface (its own error ~1e-7) to 5e-3 of the DC at 16²
// samples (measured 2–2.5e-3) and to 1e-3 at 64².
TEST(AreaLights, RectLightIsLambertsPolygon) {
    const double a = 0.8, b = 0.5, d = 0.6, L = 7.0;
    scene::Scene s;
    s.lights.push_back(rectLight({0.0, d, 0.0}, {a, 0.0, 0.0}, {0.0, 0.0, b}, L)); // emits towards u × v = −y
    const scene::RayTracer t(s);
    const glm::dvec3 p(0.0);
    const double omega = std::atan(a * b / (d * std::sqrt(a * a + b * b + d * d)));
    const int order = 6;
    const sh::RadianceSH c = sampled(t, p, order, 16);
    EXPECT_NEAR(c[0].x, L * omega / std::sqrt(4 * kPi), 1e-12);

    const glm::dvec3 phi = vectorIrradiance({{0, d, 0}, {a, d, 0}, {a, d, b}, {0, d, b}}, p);
    const std::vector<double> yx = sh::evalBasis(2, {1, 0, 0}), yy = sh::evalBasis(2, {0, 1, 0}), yz = sh::evalBasis(2, {0, 0, 1});
    for (std::size_t i = 1; i < 4; ++i) {
        const double expected = L * glm::dot(glm::dvec3(yx[i], yy[i], yz[i]), phi);
        EXPECT_NEAR(c[i].x, expected, 1e-3 * L * glm::length(phi)) << "band 1, coefficient " << i;
    }
    // Off the corner, at a slant, and a two-sided light seen from behind.
    scene::Light slanted = rectLight({-0.3, 1.0, 0.2}, {0.6, 0.3, 0.0}, {0.0, 0.2, 0.7}, L);
    for (bool flip : {false, true}) {
        scene::Scene s2;
        scene::Light l = slanted;
        if (flip) {
            l.twoSided = true;
            std::swap(l.edgeU, l.edgeV);
        }
        s2.lights.push_back(l);
        const scene::RayTracer t2(s2);
        const std::vector<double> ref = quadratureSH(l, p, order, 2000);
        for (int m : {16, 64}) {
            const sh::RadianceSH got = sampled(t2, p, order, m);
            double worst = 0.0;
            for (std::size_t i = 0; i < got.size(); ++i) worst = std::max(worst, std::abs(got[i].x - ref[i]));
            EXPECT_LE(worst, (m == 16 ? 5e-3 : 1e-3) * ref[0]) << (flip ? "two-sided, from behind" : "one-sided") << ", " << m << "^2";
            std::printf("[ measure  ] slanted rect%s, order %d, %d^2 samples: max coefficient error %.2e of the DC\n", flip ? " (back)" : "",
                        order, m, worst / ref[0]);
        }
    }
    scene::Scene s3;
    s3.lights.push_back(slanted);
    std::swap(s3.lights[0].edgeU, s3.lights[0].edgeV); // now faces away from p
    const scene::RayTracer t3(s3);
    EXPECT_EQ(sampled(t3, p, order, 4)[0], glm::dvec3(0.0));
    // A parallelogram that is not a rectangle: uniform in area, same integral.
    scene::Scene s4;
    s4.lights.push_back(rectLight({-0.3, 1.0, 0.2}, {0.6, 0.0, 0.0}, {0.3, 0.0, 0.5}, L));
    const scene::RayTracer t4(s4);
    const sh::RadianceSH par = sampled(t4, p, 3, 32);
    const std::vector<double> parRef = quadratureSH(s4.lights[0], p, 3, 2000);
    for (std::size_t i = 0; i < par.size(); ++i) EXPECT_NEAR(par[i].x, parRef[i], 3e-3 * parRef[0]) << "parallelogram, coefficient " << i;
}

// A black sphere (a zero-radiance sphere light: an exact Embree sphere) half in front of a
// rect light: the samples' shadow rays see it as the capture's texels do. The reference is
// the capture's own light texels at 6×128² with 2×2 supersampling. Its error is on the ~310
// texels the silhouettes (the blocker's and the light's) cross, each off by about an eighth of
// its coverage with random sign: L Ω_t |Y| √310 / 8 ≈ 0.3% of the DC; the samples' own error
// at 32² is ~0.1%. Tolerance 1% of the unshadowed DC.
TEST(AreaLights, AnOccluderShadowsItAsAFineCaptureDoes) {
    scene::Scene s;
    s.lights.push_back(rectLight({-0.5, 2.0, -0.5}, {1.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 4.0));
    scene::Light blocker;
    blocker.type = scene::LightType::Sphere;
    blocker.center = {0.35, 1.0, 0.0};
    blocker.radius = 0.3;
    s.lights.push_back(blocker);
    const scene::RayTracer t(s);
    const int order = 3, res = 128;
    cubemap::CaptureOptions co;
    co.resolution = res;
    co.supersample = 2;
    co.separateAreaLights = true;
    const cubemap::Capture cap = cubemap::renderCubeMap(t, glm::dvec3(0.0), co);
    sh::RadianceSH ref(order);
    sh::CubeProjection(order, res).projectPlanar(cap.lightRed, cap.lightGreen, cap.lightBlue, ref);
    const sh::RadianceSH got = sampled(t, glm::dvec3(0.0), order, 32);
    SplitMix64 none(1);
    scene::Scene open;
    open.lights.push_back(s.lights[0]);
    const scene::RayTracer to(open);
    const sh::RadianceSH unshadowed = cubemap::areaLightsSH(to, glm::dvec3(0.0), order, 32, none);
    EXPECT_LT(got[0].x, 0.95 * unshadowed[0].x) << "the blocker must cast a shadow";
    double worst = 0.0;
    for (std::size_t i = 0; i < got.size(); ++i) {
        EXPECT_NEAR(got[i].x, ref[i].x, 1e-2 * unshadowed[0].x) << "coefficient " << i;
        worst = std::max(worst, std::abs(got[i].x - ref[i].x));
    }
    std::printf("[ measure  ] rect light behind a black sphere: shadowed DC %.3f of unshadowed, max coefficient error %.2e of it\n",
                got[0].x / unshadowed[0].x, worst / unshadowed[0].x);
}

// What the bake gains: the direct light of the Cornell box's ceiling light at points below
// it, as irradiance along ±X ±Y ±Z of the L2 SH, against a reference SH (the light texels of a
// 6×256² capture, 2×2 supersampled). The capture's own light texels at R = 16 alias (the
// issue's "about 2× from one side"); areaLightsSH at the bake's 16² samples must do at least
// as well on average as the texels at R = 64 (the bar), and at every point better
// than the texels at R = 16 or within the reference's own 1%.
TEST(AreaLights, UnderTheCornellLightSixteenBeatsTheCapturesSixtyFour) {
    test::TracedScene cornell("cornell_box");
    const scene::RayTracer& t = cornell.tracer;
    const scene::Light& light = cornell.scene.lights.at(0);
    const glm::dvec3 centre = light.corner + 0.5 * (light.edgeU + light.edgeV);
    const int order = 3;
    auto texels = [&](const glm::dvec3& p, int res, int super) {
        cubemap::CaptureOptions co;
        co.resolution = res;
        co.supersample = super;
        co.seed = 5;
        co.separateAreaLights = true;
        const cubemap::Capture cap = cubemap::renderCubeMap(t, p, co);
        sh::RadianceSH out(order);
        sh::CubeProjection(order, res).projectPlanar(cap.lightRed, cap.lightGreen, cap.lightBlue, out);
        return out;
    };
    // Worst relative irradiance error over the six axes, floored at 10% of the facing value
    // (the bake report's floor), of `got` against `ref`.
    auto axisError = [](const sh::RadianceSH& got, const sh::RadianceSH& ref) {
        EXPECT_GT(ref[0].y, 0.0) << "every point sees the light";
        static const glm::dvec3 axes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
        double top = 0.0, worst = 0.0;
        for (const glm::dvec3& n : axes) top = std::max(top, sh::irradiance(ref, n).y);
        for (const glm::dvec3& n : axes) {
            const double e = sh::irradiance(ref, n).y;
            worst = std::max(worst, std::abs(sh::irradiance(got, n).y - e) / std::max(std::abs(e), 0.1 * top));
        }
        return worst;
    };
    double mean16 = 0.0, mean64 = 0.0, meanNew = 0.0;
    int points = 0;
    for (double below : {0.05, 0.15, 0.3, 0.5}) {
        for (const glm::dvec3 side : {glm::dvec3(-0.1, 0.0, 0.0), glm::dvec3(0.0), glm::dvec3(0.0, 0.0, 0.1)}) {
            const glm::dvec3 p = centre + side - glm::dvec3(0.0, below, 0.0);
            const sh::RadianceSH ref = texels(p, 256, 2);
            const double e16 = axisError(texels(p, 16, 1), ref), e64 = axisError(texels(p, 64, 1), ref);
            const double eNew = axisError(sampled(t, p, order, 16), ref);
            std::printf("[ measure  ] %.2f m below, (%.1f, %.1f) m aside: capture texels R=16 %.1f%%, R=64 %.1f%%; areaLightsSH 16^2 %.1f%%\n",
                        below, side.x, side.z, 100 * e16, 100 * e64, 100 * eNew);
            EXPECT_LE(eNew, std::max(e16, 0.01)) << below << " m below, (" << side.x << ", " << side.z << ") m aside";
            mean16 += e16;
            mean64 += e64;
            meanNew += eNew;
            ++points;
        }
    }
    std::printf("[ measure  ] mean over %d points: capture texels R=16 %.1f%%, R=64 %.1f%%; areaLightsSH 16^2 %.1f%%\n", points,
                100 * mean16 / points, 100 * mean64 / points, 100 * meanNew / points);
    EXPECT_LE(meanNew, mean64);
}

TEST(AreaLights, BadSampleCountsAreNamed) {
    scene::Scene s;
    const scene::RayTracer t(s);
    SplitMix64 rng(1);
    EXPECT_THROW(cubemap::areaLightsSH(t, glm::dvec3(0.0), 3, 0, rng), InvalidArgument);
    EXPECT_THROW(cubemap::areaLightsSH(t, glm::dvec3(0.0), 3, 5000, rng), InvalidArgument);
}
