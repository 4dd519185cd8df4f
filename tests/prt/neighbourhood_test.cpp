// Neighbourhood transfer (nimbus/prt/neighbourhood.h): a sphere over the plane, against the
// closed form of its shadow and its bounce.
#include "sphere_transfer.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/sampling.h>
#include <nimbus/lattice/runtime_light.h>
#include <nimbus/prt/neighbourhood_bake.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <cstdio>
#include <vector>

using namespace nimbus;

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
        prt::NeighbourhoodOptions o;
        o.resolution = 33;
        o.planeOffset = 0.5;
        o.directions = 4096;
        o.upperLightOnly = false; // the object lit by the whole sky, as the closed form
        const prt::NeighbourhoodTransfer t = prt::computeNeighbourhood(sphere, o);
        EXPECT_NEAR(double(t.planeY), -1.5, 1e-3);
        EXPECT_NEAR(double(t.size), 8.0, 1e-3);
        std::vector<glm::vec3> sky(9, glm::vec3(0.0f));
        sky[0] = glm::vec3(float(std::sqrt(4.0 * kPi)));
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
    prt::NeighbourhoodOptions o;
    o.resolution = 33;
    o.planeOffset = 0.5;
    o.directions = 4096;
    const prt::NeighbourhoodTransfer t = prt::computeNeighbourhood(sphere, o);
    std::vector<glm::vec3> sky(9, glm::vec3(0.0f));
    sky[0] = glm::vec3(float(std::sqrt(4.0 * kPi)));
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
