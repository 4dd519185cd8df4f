// The runtime lights' closed forms (nimbus/lattice/runtime_light.h) for sphere and rect
// lights: against brute-force quadrature in double, at the extremes (straddling and grazing
// the horizon, behind a one-sided rect, at and inside a sphere, far and tiny), and the
// identities they must keep (Lambert's n · F above the horizon, continuity where a sphere
// meets the horizon).
#include <nimbus/core/constants.h>
#include <nimbus/lattice/runtime_light.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

using namespace nimbus;

namespace {

lattice::RuntimeLight rect(const glm::vec3& corner, const glm::vec3& u, const glm::vec3& v, bool twoSided = false) {
    lattice::RuntimeLight l;
    l.type = lattice::RuntimeLightType::Rect;
    l.position = corner;
    l.edgeU = u;
    l.edgeV = v;
    l.twoSided = twoSided;
    l.intensity = {2.0f, 1.0f, 0.5f};
    return l;
}

lattice::RuntimeLight sphere(const glm::vec3& centre, float radius) {
    lattice::RuntimeLight l;
    l.type = lattice::RuntimeLightType::Sphere;
    l.position = centre;
    l.radius = radius;
    l.intensity = {2.0f, 1.0f, 0.5f};
    return l;
}

// E/L of a rect by the midpoint rule over its area, m² cells: ∫ max(0, n·w) cos θ_l / r² dA,
// the horizon clipped by the max; only the emitting side (both for a two-sided one).
double rectQuadrature(const lattice::RuntimeLight& l, const glm::dvec3& p, const glm::dvec3& n, int m) {
    const glm::dvec3 u(l.edgeU), v(l.edgeV), c(l.position);
    const glm::dvec3 cr = glm::cross(u, v);
    const double area = glm::length(cr);
    const glm::dvec3 nl = cr / area;
    const double side = glm::dot(p - c, nl);
    if (side == 0.0 || (side < 0.0 && !l.twoSided)) return 0.0;
    double e = 0.0;
    for (int a = 0; a < m; ++a)
        for (int b = 0; b < m; ++b) {
            const glm::dvec3 q = c + (a + 0.5) / m * u + (b + 0.5) / m * v;
            const glm::dvec3 d = q - p;
            const double r2 = glm::dot(d, d);
            const glm::dvec3 w = d / std::sqrt(r2);
            e += std::max(0.0, glm::dot(n, w)) * std::abs(glm::dot(nl, w)) / r2;
        }
    return e * area / (double(m) * m);
}

// E/L of a sphere by the midpoint rule over its cap of directions (uniform in cos θ' and φ
// about the axis towards the centre), the horizon clipped by the max.
double sphereQuadrature(const lattice::RuntimeLight& l, const glm::dvec3& p, const glm::dvec3& n, int m) {
    const glm::dvec3 d = glm::dvec3(l.position) - p;
    const double dist = glm::length(d);
    const glm::dvec3 z = d / dist;
    const glm::dvec3 x = glm::normalize(glm::cross(std::abs(z.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0), z));
    const glm::dvec3 y = glm::cross(z, x);
    const double cosMax = std::sqrt(1.0 - double(l.radius) * double(l.radius) / (dist * dist));
    double e = 0.0;
    for (int a = 0; a < m; ++a)
        for (int b = 0; b < 2 * m; ++b) {
            const double ct = 1.0 - (a + 0.5) / m * (1.0 - cosMax), st = std::sqrt(1.0 - ct * ct);
            const double phi = 2.0 * kPi * (b + 0.5) / (2 * m);
            const glm::dvec3 w = st * std::cos(phi) * x + st * std::sin(phi) * y + ct * z;
            e += std::max(0.0, glm::dot(n, w));
        }
    return e * 2.0 * kPi * (1.0 - cosMax) / (2.0 * m * m);
}

double red(const glm::vec3& e) { return double(e.x) / 2.0; } // the lights' red radiance is 2

} // namespace

// A 1 × 0.5 m rect against the quadrature, from points in front of it with normals facing
// it, tilted so that its horizon cuts the rect, grazing, facing away, and behind it. The
// quadrature's own error at 600² cells is below 1e-5 of E at these distances (≥ 0.15 m, the
// cells ≤ 1.7 mm); the closed form sums four or five float angles: 2e-5 of the largest
// irradiance in the case is the bound.
TEST(RuntimeLightClosedForm, RectMatchesQuadratureAtEveryHorizon) {
    constexpr double kTolerance = 2e-5;
    const lattice::RuntimeLight l = rect({-0.5f, 2.0f, -0.25f}, {1.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.5f}); // emits down (−Y)
    ASSERT_LT(glm::cross(l.edgeU, l.edgeV).y, 0.0f);
    struct Case {
        glm::dvec3 p, n;
    };
    const Case cases[] = {
        {{0.0, 0.0, 0.0}, {0, 1, 0}},                                   // straight below, facing it
        {{0.3, 1.85, 0.1}, {0, 1, 0}},                                  // 15 cm below, off centre
        {{0.0, 1.0, 0.0}, glm::normalize(glm::dvec3(1, 0.2, 0))},       // the horizon cuts the rect
        {{0.2, 1.6, -0.1}, glm::normalize(glm::dvec3(-0.3, 0.1, 1))},   // cut the other way
        {{0.0, 1.0, 0.0}, {1, 0, 0}},                                   // grazing: half of it above
        {{1.5, 1.5, 0.0}, glm::normalize(glm::dvec3(-1, 1, 0))},        // to the side
        {{0.0, 1.0, 0.0}, {0, -1, 0}},                                  // facing away: none
    };
    for (const Case& c : cases) {
        const double want = rectQuadrature(l, c.p, c.n, 600);
        const double got = red(lattice::directIrradiance(l, glm::vec3(c.p), glm::vec3(c.n)));
        const double scale = std::max(want, rectQuadrature(l, c.p, {0, 1, 0}, 200));
        EXPECT_NEAR(got, want, kTolerance * scale) << "at " << c.p.x << "," << c.p.y << "," << c.p.z;
    }
    // Behind a one-sided rect: nothing; a two-sided one lights it as the quadrature says.
    const glm::vec3 above(0.1f, 2.5f, 0.0f);
    EXPECT_EQ(lattice::directIrradiance(l, above, {0, -1, 0}), glm::vec3(0.0f));
    const lattice::RuntimeLight both = rect(l.position, l.edgeU, l.edgeV, true);
    const double wantBehind = rectQuadrature(both, glm::dvec3(above), {0, -1, 0}, 600);
    EXPECT_GT(wantBehind, 0.1);
    EXPECT_NEAR(red(lattice::directIrradiance(both, above, {0, -1, 0})), wantBehind, kTolerance * wantBehind);
}

// Lambert: with the whole rect above a surface's horizon, E(n) = n · F, F the vector
// irradiance incidentLight returns (length and direction). Far away a 1 cm light is a point:
// L A cos θ_l cos θ / r² (the atan2 form keeps its tiny angles; acos of a float dot product
// would lose them: 1e-4 relative here, where acos is off by tens of percent).
TEST(RuntimeLightClosedForm, RectIsLambertsVectorIrradiance) {
    const lattice::RuntimeLight l = rect({-0.5f, 2.0f, -0.25f}, {1.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.5f});
    const glm::vec3 p(0.2f, 0.5f, 0.1f);
    const lattice::Incident in = lattice::incidentLight(l, p);
    EXPECT_NEAR(glm::length(in.towards), 1.0f, 1e-6f);
    EXPECT_GT(in.towards.y, 0.9f); // up, towards the light
    for (const glm::vec3 n : {glm::vec3(0, 1, 0), glm::normalize(glm::vec3(0.3f, 1, 0.2f)), glm::normalize(glm::vec3(-0.2f, 1, -0.4f))}) {
        const glm::vec3 e = lattice::directIrradiance(l, p, n);
        EXPECT_NEAR(e.x, in.irradiance.x * glm::dot(n, in.towards), 1e-5f * in.irradiance.x);
    }
    const lattice::RuntimeLight tiny = rect({-0.005f, 10.0f, -0.005f}, {0.01f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.01f});
    const double point = 1e-4 / 100.0; // A / r², both cosines 1
    EXPECT_NEAR(red(lattice::directIrradiance(tiny, {0, 0, 0}, {0, 1, 0})), point, 1e-4 * point);
}

// A sphere against the quadrature: wholly above the horizon (the closed form π L sin²σ cos θ),
// straddling it at several angles (Snyder's form), wholly below (0). The quadrature at
// 800 × 1600 cells is within 1e-5 where the cap is above the horizon and, where the max kinks
// across the cap, within 2e-4 of the facing irradiance (measured); the bound is 3e-4 of it.
TEST(RuntimeLightClosedForm, SphereMatchesQuadratureAcrossTheHorizon) {
    constexpr double kTolerance = 3e-4;
    const lattice::RuntimeLight l = sphere({0.0f, 2.0f, 0.0f}, 0.5f);
    const glm::dvec3 p(0.0, 0.0, 0.0);
    const double facing = kPi * 0.25 / 4.0; // π sin²σ, sin σ = 0.5 / 2
    EXPECT_NEAR(red(lattice::directIrradiance(l, glm::vec3(p), {0, 1, 0})), facing, 1e-6 * facing);
    for (const double deg : {0.0, 40.0, 70.0, 80.0, 85.0, 90.0, 95.0, 100.0, 103.0, 110.0}) {
        const double t = deg * kPi / 180.0;
        const glm::dvec3 n(std::sin(t), std::cos(t), 0.0);
        const double want = sphereQuadrature(l, p, n, 800);
        const double got = red(lattice::directIrradiance(l, glm::vec3(p), glm::vec3(n)));
        EXPECT_NEAR(got, want, kTolerance * facing) << deg << " degrees from the centre";
    }
    // Continuous where the cap touches the horizon (θ = 90° − σ): the two forms meet.
    const double edge = kPi / 2.0 - std::asin(0.25);
    for (const double dt : {-1e-3, 1e-3}) {
        const glm::dvec3 n(std::sin(edge + dt), std::cos(edge + dt), 0.0);
        EXPECT_NEAR(red(lattice::directIrradiance(l, glm::vec3(p), glm::vec3(n))), facing * std::cos(edge + dt), 1e-3 * facing);
    }
}

// The extremes stay finite and bounded by π L (a surface inside a hemisphere of the light's
// radiance): on a sphere's surface and inside it (nothing: a point inside sees none, as the
// capture), on a rect's plane and at its corner, at non-finite positions, with a zero normal.
TEST(RuntimeLightClosedForm, ExtremesStayFinite) {
    const lattice::RuntimeLight s = sphere({0.0f, 0.0f, 0.0f}, 1.0f);
    const lattice::RuntimeLight r = rect({0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 1.0f}, {1.0f, 0.0f, 0.0f});
    const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
    const glm::vec3 points[] = {{0.0f, 1.0f, 0.0f}, {0.0f, 1.00001f, 0.0f}, {0.0f, 0.5f, 0.0f}, {0.0f, 0.0f, 0.0f}, {0.5f, 0.0f, 0.5f},
                                {0.5f, -1e-7f, 0.5f}, {inf, 0.0f, 0.0f}, {nan, 1.0f, 0.0f}, {1e30f, -1e30f, 0.0f}};
    const glm::vec3 normals[] = {{0, 1, 0}, {0, -1, 0}, {1, 0, 0}, {0, 0, 0}};
    for (const lattice::RuntimeLight& l : {s, r})
        for (const glm::vec3& p : points)
            for (const glm::vec3& n : normals) {
                const glm::vec3 e = lattice::directIrradiance(l, p, n);
                const lattice::Incident in = lattice::incidentLight(l, p);
                for (int c = 0; c < 3; ++c) {
                    EXPECT_TRUE(std::isfinite(e[c]) && e[c] >= 0.0f && e[c] <= float(kPi) * l.intensity[c] * 1.0001f)
                        << int(l.type) << " at " << p.x << "," << p.y << "," << p.z << ": " << e[c];
                    EXPECT_TRUE(std::isfinite(in.irradiance[c]) && in.irradiance[c] >= 0.0f);
                }
            }
    EXPECT_EQ(lattice::directIrradiance(s, {0.0f, 0.5f, 0.0f}, {0, 1, 0}), glm::vec3(0.0f)); // inside
    const double justOut = red(lattice::directIrradiance(s, {0.0f, 1.0001f, 0.0f}, {0, -1, 0}));
    EXPECT_NEAR(justOut, kPi, 0.02); // at the surface: the limit π L
}
