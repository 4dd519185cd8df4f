// Neighbourhood transfer (nimbus/prt/neighbourhood.h): a sphere over the plane, against the
// closed form of its shadow and its bounce.
#include "sphere_transfer.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/sampling.h>
#include <nimbus/lattice/runtime_light.h>
#include <nimbus/prt/neighbourhood_bake.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <cstdio>
#include <vector>

using namespace nimbus;

namespace {

// The tests' setting: a unit sphere at the origin, its plane 0.5 below it (y = −1.5), 8 wide
// (four times the sphere's width), on 33² points, 4,096 directions a point.
prt::NeighbourhoodOptions overThePlane(bool upperLightOnly, bool groundCoupling = false) {
    prt::NeighbourhoodOptions o;
    o.resolution = 33;
    o.planeOffset = 0.5;
    o.directions = 4096;
    o.upperLightOnly = upperLightOnly;
    o.groundCoupling = groundCoupling;
    return o;
}

// A uniform sky of radiance 1 at order 3.
std::vector<glm::vec3> uniformSky() {
    std::vector<glm::vec3> sky(9, glm::vec3(0.0f));
    sky[0] = glm::vec3(float(std::sqrt(4.0 * kPi)));
    return sky;
}

} // namespace

// Under a uniform sky of radiance L, a sphere of albedo ρ (unshadowed: it sends ρ L everywhere)
// over the plane takes from a receiver point the sky it hides and gives back ρ L over the same
// solid angle: ΔL_out = −(1 − ρ) L F / π per unit receiver albedo, F the irradiance factor of
// a uniform sphere seen from the point (π sin²σ cos θ, clipped at the horizon: Snyder's closed
// form, lattice::detail::sphereIrradianceFactor). Checked under the centre and out to where
// the sphere sinks below the horizon, and zero beyond the square; with ρ = 0 it is the shadow
// alone.
// kCap: 4,096 directions resolve the sphere's outline to about 1% of the effect, and the
// 1,280-facet sphere is slightly smaller than its circumscribed one (0.6% under the centre,
// measured): 2% of the largest effect.
TEST(PrtNeighbourhood, ASphereOverThePlaneMatchesItsClosedForm) {
    constexpr double kCap = 0.02;
    for (const double rho : {0.0, 0.6}) {
        const prt::TransferField sphere = test::sphereTransfer(3, prt::TransferKind::Unshadowed, glm::dvec3(rho), 3);
        // The object lit by the whole sky, as the closed form.
        const prt::NeighbourhoodTransfer t = prt::computeNeighbourhood(sphere, overThePlane(false));
        EXPECT_NEAR(double(t.planeY), -1.5, 1e-3);
        EXPECT_NEAR(double(t.size), 8.0, 1e-3);
        const std::vector<glm::vec3> sky = uniformSky();
        const double kCentre = 1.0 / 2.25; // sin²σ under the centre, 1.5 below a unit sphere: the largest effect
        for (const double r : {0.0, 0.97, 1.94, 2.91}) { // on cell centres (8 / 33 apart)
            const glm::dvec3 toCentre = glm::dvec3(0.0) - glm::dvec3(r, double(t.planeY), 0.0);
            const double d = glm::length(toCentre), cosTheta = toCentre.y / d, sin2 = 1.0 / (d * d);
            const double want = -(1.0 - rho) * double(lattice::detail::sphereIrradianceFactor(float(cosTheta), float(sin2))) / kPi;
            const double got = double(prt::neighbourhoodRadiance(t, glm::vec3(float(r), 0.0f, 0.0f), sky).x);
            std::printf("[ measure  ] rho %.1f, r %.2f: %.5f, closed form %.5f\n", rho, r, got, want);
            EXPECT_NEAR(got, want, kCap * (1.0 - rho) * kCentre) << "r = " << r;
        }
        EXPECT_EQ(prt::neighbourhoodRadiance(t, glm::vec3(4.5f, 0.0f, 0.0f), sky), glm::vec3(0.0f)) << "beyond the square";
    }
}

// By default the bounce is the object's response to the light from above the plane only (Note
// [Bounce from above]): under a uniform upper sky an unshadowed sphere sends ρ L (1 + n_y)/2
// (exact at order 3: the step's band 2 vanishes and Â_l = 0 for odd l ≥ 3), so a receiver gets
// −L F/π for the sky hidden plus (1/π) ∫ cos ρ L (1 + n_y)/2 over the sphere's outline — here
// integrated over 2²⁰ directions against the analytic sphere. The sphere's underside, facing
// the plane, is dark: the bounce is far below the whole-sky one.
// kCap: as above.
TEST(PrtNeighbourhood, TheBounceIsOfTheLightFromAbove) {
    constexpr double kCap = 0.02, rho = 0.6;
    const prt::TransferField sphere = test::sphereTransfer(3, prt::TransferKind::Unshadowed, glm::dvec3(rho), 3);
    const prt::NeighbourhoodTransfer t = prt::computeNeighbourhood(sphere, overThePlane(true));
    const std::vector<glm::vec3> sky = uniformSky();
    std::vector<glm::dvec3> dirs;
    fibonacciCapDirections(1 << 20, 0.0, 0.0, dirs);
    for (const double r : {0.0, 0.97, 1.94}) {
        const glm::dvec3 x(r, double(t.planeY), 0.0);
        double sum = 0.0;
        for (const glm::dvec3& d0 : dirs) {
            const glm::dvec3 d(d0.x, d0.z, d0.y); // about +Y
            const double b = glm::dot(x, d), c = glm::dot(x, x) - 1.0, disc = b * b - c;
            if (disc < 0.0 || -b - std::sqrt(disc) < 0.0) continue;
            const glm::dvec3 hit = x + (-b - std::sqrt(disc)) * d; // the unit sphere's near side
            sum += d.y * (rho * (1.0 + hit.y) / 2.0 - 1.0);
        }
        const double want = sum * (2.0 * kPi / double(dirs.size())) / kPi;
        const double got = double(prt::neighbourhoodRadiance(t, glm::vec3(float(r), 0.0f, 0.0f), sky).x);
        std::printf("[ measure  ] light from above, r %.2f: %.5f, reference %.5f\n", r, got, want);
        EXPECT_NEAR(got, want, kCap / 2.25) << "r = " << r;
    }
}

// Ground coupling: a vertex of the sphere that sees the plane sees its change there, the
// closed form above: G·L = ρ_v/π ∫ cos θ ΔL_out(q(ω)) dω over the directions that reach the
// square, ΔL_out = −(1 − ρ) L F/π. Integrated here over 2¹⁶ directions with Snyder's F, for the
// lowest vertex (facing the plane, every downward ray reaches it), one on the equator (half of
// them) and the highest (none: exactly zero), against shadeGround of the precomputed G.
// kGround: the grid's F carries kCap (2% of the largest effect) and its bilinear steps; the
// vertex's 4,096 directions another 1%: 3% of the largest effect the lowest vertex sees.
TEST(PrtNeighbourhood, GroundCouplingIsTheShadowTheVerticesSee) {
    constexpr double kGround = 0.03, rho = 0.5;
    const prt::TransferField sphere = test::sphereTransfer(3, prt::TransferKind::Unshadowed, glm::dvec3(rho), 3);
    const prt::NeighbourhoodTransfer t = prt::computeNeighbourhood(sphere, overThePlane(false, true));
    ASSERT_EQ(t.ground.size(), sphere.vertexCount() * 9 * 3);
    const std::vector<glm::vec3> sky = uniformSky();
    constexpr float kBase = 10.0f; // shadeGround clamps at zero: shade from a positive radiance
    std::vector<glm::vec3> out(sphere.vertexCount(), glm::vec3(kBase));
    prt::shadeGround(t, sky, glm::vec3(1.0f, 0.5f, 0.0f), out);
    std::size_t lowest = 0, highest = 0, equator = 0;
    for (std::size_t v = 0; v < sphere.vertexCount(); ++v) {
        if (sphere.positions[v].y < sphere.positions[lowest].y) lowest = v;
        if (sphere.positions[v].y > sphere.positions[highest].y) highest = v;
        if (std::abs(sphere.positions[v].y) < std::abs(sphere.positions[equator].y)) equator = v;
    }
    std::vector<glm::dvec3> dirs;
    fibonacciCapDirections(1 << 16, 0.0, 0.0, dirs);
    double largest = 0.0;
    for (const std::size_t v : {lowest, equator, highest}) {
        const glm::dvec3 p(sphere.positions[v]), n(sphere.normals[v]);
        const Frame frame = Frame::fromZ(n);
        double sum = 0.0;
        for (const glm::dvec3& d : dirs) {
            const glm::dvec3 dir = frame.toWorld(d);
            if (dir.y >= 0.0) continue;
            const glm::dvec3 q = p + (double(t.planeY) - p.y) / dir.y * dir;
            if (std::abs(q.x) > 4.0 || std::abs(q.z) > 4.0) continue; // beyond the square
            const glm::dvec3 toCentre = -q;
            const double dist = glm::length(toCentre);
            const double F = double(lattice::detail::sphereIrradianceFactor(float(toCentre.y / dist), float(1.0 / (dist * dist))));
            sum += d.z * -(1.0 - rho) * F / kPi;
        }
        const double want = rho / kPi * sum * 2.0 * kPi / double(dirs.size());
        if (v == lowest) largest = std::abs(want);
        const double got = double(out[v].x) - double(kBase);
        std::printf("[ measure  ] ground coupling, vertex at y = %.3f: %.5f, reference %.5f\n", double(p.y), got, want);
        EXPECT_NEAR(got, want, kGround * largest) << "vertex at y = " << p.y;
        EXPECT_NEAR(double(out[v].y) - double(kBase), 0.5 * got, 1e-5) << "the ground's albedo per channel";
        EXPECT_EQ(out[v].z, kBase) << "a black ground changes nothing";
    }
    EXPECT_EQ(out[highest].x, kBase) << "the highest vertex sees no ground";
    EXPECT_LT(double(out[lowest].x) - double(kBase), -0.5 * largest) << "the lowest sees its own shadow";
    // Clamped at zero; refused without a coupling or with the wrong vertex count.
    std::vector<glm::vec3> dark(sphere.vertexCount(), glm::vec3(0.0f));
    prt::shadeGround(t, sky, glm::vec3(1.0f), dark);
    EXPECT_EQ(dark[lowest], glm::vec3(0.0f));
    dark.pop_back();
    EXPECT_THROW(prt::shadeGround(t, sky, glm::vec3(1.0f), dark), InvalidArgument);
    prt::NeighbourhoodTransfer without = t;
    without.ground.clear();
    EXPECT_THROW(prt::shadeGround(without, sky, glm::vec3(1.0f), out), InvalidArgument);
}

TEST(PrtNeighbourhood, BadOptionsAreRefusedByName) {
    const prt::TransferField sphere = test::sphereTransfer(3, prt::TransferKind::Unshadowed, glm::dvec3(0.5), 1);
    const auto message = [&](prt::NeighbourhoodOptions o) {
        try {
            (void)prt::computeNeighbourhood(sphere, o);
        } catch (const InvalidArgument& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    prt::NeighbourhoodOptions o;
    o.resolution = 1;
    EXPECT_NE(message(o).find("resolution: expected 2 to 1024"), std::string::npos);
    o = {};
    o.directions = 8;
    EXPECT_NE(message(o).find("directions: expected 16"), std::string::npos);
    o = {};
    o.planeOffset = -1.0;
    EXPECT_NE(message(o).find("plane offset"), std::string::npos);
    prt::TransferField none = sphere;
    none.triangles.clear();
    EXPECT_THROW(prt::computeNeighbourhood(none), InvalidArgument);
}
