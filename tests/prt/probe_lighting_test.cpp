// A PRT object lit by a probe field (nimbus/prt/probe_lighting.h): the probes' SH at the
// object, its runtime lights at the transfer's order, turned into the object's frame, and the
// eight-point blend across a large object.
#include "sphere_transfer.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/prt/probe_lighting.h>
#include <nimbus/prt/transfer.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/rotation.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <functional>
#include <vector>

using namespace nimbus;

namespace {

// An order-3 field on an 8³ lattice of spacing 0.5 m from (−2, −2, −2), every probe valid,
// its SH a uniform sky of radiance sky(x) at the probe's position x (L0 only), without
// gradients or distance statistics.
lattice::ProbeField skyField(const std::function<glm::vec3(const glm::dvec3&)>& sky) {
    lattice::ProbeField f;
    f.order = 3;
    f.layout.origin = glm::dvec3(-2.0);
    f.layout.spacing = 0.5;
    f.layout.dims = glm::ivec3(8);
    const glm::ivec3 bd = f.layout.brickDims();
    std::vector<glm::ivec3> bricks;
    for (int z = 0; z < bd.z; ++z)
        for (int y = 0; y < bd.y; ++y)
            for (int x = 0; x < bd.x; ++x) bricks.emplace_back(x, y, z);
    f.allocate(bricks);
    for (std::size_t i = 0; i < f.probeCapacity(); ++i) {
        f.flags[i] = lattice::kProbeValid;
        const glm::dvec3 x = f.layout.origin + f.layout.spacing * glm::dvec3(f.probeCoord(i));
        const glm::vec3 l = sky(x) * float(std::sqrt(4.0 * kPi));
        for (int c = 0; c < 3; ++c) f.sh[i * 27 + std::size_t(c)] = l[c];
    }
    return f;
}

prt::TransferField sphereTransfer(int order, glm::dvec3 albedo) {
    return test::sphereTransfer(order, prt::TransferKind::Unshadowed, albedo, 3);
}

// P_l(t) by the three-term recurrence.
double legendre(int l, double t) {
    double p0 = 1.0, p1 = t;
    if (l == 0) return p0;
    for (int j = 2; j <= l; ++j) {
        const double p2 = ((2 * j - 1) * t * p1 - (j - 1) * p0) / j;
        p0 = p1;
        p1 = p2;
    }
    return p1;
}

runtime::SampleOptions plain() {
    runtime::SampleOptions o;
    o.leakAware = false;
    o.gradients = false;
    return o;
}

} // namespace

// Under a uniform sky of radiance L the probes give a sphere exit radiance ρ L at every vertex,
// wherever it is, however it is turned and scaled, with one sample point or eight.
// kQuadrature: the transfer's L0 is within 2e-5 of ρ/π·√π of its closed form (transfer_test).
TEST(PrtLighting, AUniformSkyGivesAlbedoTimesRadiance) {
    constexpr double kQuadrature = 1e-4;
    const glm::vec3 L(2.0f, 1.0f, 0.5f);
    const runtime::ProbeVolume probes(skyField([&](const glm::dvec3&) { return L; }));
    const glm::dvec3 albedo(0.8, 0.5, 0.3);
    const prt::TransferField f = sphereTransfer(4, albedo);
    prt::ObjectPose pose;
    pose.rotation = sh::rotationAboutAxis(glm::normalize(glm::dvec3(0.2, 1.0, -0.4)), 1.1);
    pose.scale = 0.3;
    pose.translation = {0.4, -0.2, 0.9};
    for (const int points : {1, 8}) {
        prt::ProbeLightingOptions o;
        o.samplePoints = points;
        o.sample = plain();
        const prt::ObjectLighting lit = prt::lightObject(probes, f, pose, o);
        ASSERT_EQ(lit.points.size(), std::size_t(points));
        std::vector<glm::vec3> out(f.vertexCount());
        prt::shade(f, lit, out);
        for (std::size_t v = 0; v < out.size(); v += 7)
            for (int c = 0; c < 3; ++c) ASSERT_NEAR(out[v][c], albedo[c] * double(L[c]), kQuadrature * double(L[c])) << "vertex " << v << ", " << points << " points";
    }
}

// A runtime sun enters at the transfer's order, not the probes': a sphere's order-6 unshadowed
// transfer under a sun of irradiance E and visibility v gives ρ/π E v Σ_l Â_l (2l+1)/(4π)
// P_l(n·ω) — the clamped cosine truncated at l = 5, whose l = 4 band (Â_4 = π/24) an order-3
// probe SH would lack — at each vertex's world normal n, for a rotated object.
// kQuadrature: the transfer's error at order 6 is within 7e-5 of ρ a coefficient
// (transfer_test), over 36 coefficients of |Y| ≤ 1.5: 4e-3 of ρ E/π.
TEST(PrtLighting, ARuntimeSunShadesAtTheTransfersOrder) {
    constexpr double kQuadrature = 4e-3;
    lattice::ProbeField field = skyField([](const glm::dvec3&) { return glm::vec3(0.0f); });
    lattice::RuntimeLight sun;
    sun.type = lattice::RuntimeLightType::Directional;
    sun.name = "sun";
    sun.direction = glm::normalize(glm::vec3(-0.3f, -0.8f, -0.5f));
    sun.intensity = {900.0f, 800.0f, 700.0f};
    field.runtimeLights = {sun};
    constexpr float kVisible = 0.75f;
    field.visibility.assign(field.probeCapacity(), kVisible);
    const runtime::ProbeVolume probes(std::move(field));
    const glm::dvec3 albedo(0.6);
    const prt::TransferField f = sphereTransfer(6, albedo);
    prt::ObjectPose pose;
    pose.rotation = sh::rotationAboutAxis(glm::normalize(glm::dvec3(1.0, 0.3, 0.2)), 2.0);
    pose.scale = 0.2;
    pose.translation = {0.1, 0.2, 0.3};
    prt::ProbeLightingOptions o;
    o.sample = plain();
    std::vector<glm::vec3> out(f.vertexCount());
    prt::shade(f, prt::lightObject(probes, f, pose, o), out);
    const glm::dvec3 towards = -glm::dvec3(sun.direction);
    for (std::size_t v = 0; v < out.size(); v += 5) {
        const double t = glm::dot(pose.rotation * glm::dvec3(f.normals[v]), towards);
        double kernel = 0.0;
        for (int l = 0; l < 6; ++l) kernel += sh::clampedCosineCoefficient(l) * (2 * l + 1) / (4 * kPi) * legendre(l, t);
        for (int c = 0; c < 3; ++c) {
            const double e = double(sun.intensity[c]), expected = albedo[c] / kPi * e * double(kVisible) * kernel;
            ASSERT_NEAR(out[v][c], expected, kQuadrature * albedo[c] * e / kPi) << "vertex " << v << " at n·ω = " << t;
        }
    }
    // With Layer::Baked the sun is left out: the probes' SH here is black.
    o.sample.layer = runtime::Layer::Baked;
    prt::shade(f, prt::lightObject(probes, f, pose, o), out);
    for (const glm::vec3& e : out) ASSERT_EQ(e, glm::vec3(0.0f));
}

// Across a large object under a sky that brightens linearly along x, eight sample points give
// each vertex the sky at its own place (a trilinear blend of a linear function is exact),
// where the centre alone gives every vertex the sky at the centre.
// kBlend: the transfer's quadrature (1e-4 of ρ L, as above) on sky values up to 3.
TEST(PrtLighting, EightPointsFollowTheLightAcrossALargeObject) {
    constexpr double kBlend = 3e-4;
    const auto sky = [](const glm::dvec3& x) { return glm::vec3(float(1.5 + 0.5 * x.x)); };
    const runtime::ProbeVolume probes(skyField(sky));
    const prt::TransferField f = sphereTransfer(3, glm::dvec3(1.0));
    prt::ObjectPose pose;
    pose.scale = 1.4; // 2.8 m across: from x = −1.4 to 1.4 inside the lattice's −2 to 1.5
    pose.translation = {0.0, -0.25, 0.0};
    prt::ProbeLightingOptions o;
    o.sample = plain();
    o.samplePoints = 8;
    std::vector<glm::vec3> out(f.vertexCount()), centre(f.vertexCount());
    prt::shade(f, prt::lightObject(probes, f, pose, o), out);
    o.samplePoints = 1;
    prt::shade(f, prt::lightObject(probes, f, pose, o), centre);
    double spread = 0.0;
    for (std::size_t v = 0; v < out.size(); ++v) {
        const double expected = sky(pose.toWorld(glm::dvec3(f.positions[v]))).x;
        ASSERT_NEAR(out[v].x, expected, kBlend) << "vertex " << v;
        ASSERT_NEAR(centre[v].x, sky(pose.translation).x, kBlend) << "vertex " << v;
        spread = std::max(spread, std::abs(expected - double(centre[v].x)));
    }
    EXPECT_GT(spread, 0.6) << "the centre alone misses the gradient by up to 0.5 × 1.4 m";
}

// The packed layout (the runtime's vectorised path) shades as the per-vertex reference, at 1
// and 8 points and with the lighting given directly, for a vertex count that leaves a padded
// last block, and its lighting is the same from the box kept at packing.
// kRounding: the same products summed in another order, in float (27 to 108 terms).
TEST(PrtLighting, PackedShadingMatchesTheReference) {
    constexpr double kRounding = 2e-6;
    const auto sky = [](const glm::dvec3& x) { return glm::vec3(float(1.5 + 0.5 * x.x), 1.0f, float(0.8 - 0.2 * x.z)); };
    const runtime::ProbeVolume probes(skyField(sky));
    for (const int order : {3, 6}) {
        prt::TransferField f = test::sphereTransfer(order, prt::TransferKind::Shadowed, glm::dvec3(0.7, 0.5, 0.3), 3);
        ASSERT_NE(f.vertexCount() % prt::kShadeBlock, 0u) << "a padded last block";
        // Lighting with every coefficient set, so that every term counts.
        std::vector<glm::vec3> l(std::size_t(order * order));
        for (std::size_t k = 0; k < l.size(); ++k) l[k] = glm::vec3(1.0f / float(k + 1), 0.5f - 0.1f * float(k % 7), 0.3f);
        const prt::PackedTransfer packed = prt::packTransfer(f);
        std::vector<glm::vec3> want(f.vertexCount()), got(f.vertexCount());
        prt::shade(f, l, want);
        prt::shade(packed, l, got);
        for (std::size_t v = 0; v < want.size(); ++v)
            for (int c = 0; c < 3; ++c)
                ASSERT_NEAR(got[v][c], want[v][c], kRounding * std::max(1.0, std::abs(double(want[v][c])))) << "vertex " << v << ", order " << order;
        prt::ObjectPose pose;
        pose.scale = 1.2;
        pose.rotation = sh::rotationAboutAxis(glm::normalize(glm::dvec3(0.3, 1.0, 0.1)), 0.8);
        pose.translation = {-0.1, 0.0, 0.1};
        for (const int points : {1, 8}) {
            prt::ProbeLightingOptions o;
            o.sample = plain();
            o.samplePoints = points;
            const prt::ObjectLighting a = prt::lightObject(probes, f, pose, o), b = prt::lightObject(probes, packed, pose, o);
            ASSERT_EQ(a.sh, b.sh);
            prt::shade(f, a, want);
            prt::shade(packed, b, got);
            for (std::size_t v = 0; v < want.size(); ++v)
                for (int c = 0; c < 3; ++c)
                    ASSERT_NEAR(got[v][c], want[v][c], kRounding * std::max(1.0, std::abs(double(want[v][c])))) << "vertex " << v << ", " << points << " points";
        }
    }
}

// An object outside the lattice is lit by its nearest edge (Outside::Clamp) or faded to the
// fallback (Outside::Fade), finite either way, at 1 and 8 points, however far.
TEST(PrtLighting, AnObjectOutsideTheLatticeIsLitByItsEdgeOrTheFallback) {
    constexpr double kQuadrature = 1e-4; // as AUniformSkyGivesAlbedoTimesRadiance
    runtime::ProbeVolume probes(skyField([](const glm::dvec3& x) { return glm::vec3(float(1.5 + 0.5 * x.x)); }));
    probes.setFallback(std::vector<glm::vec3>(9, glm::vec3(0.0f)));
    const prt::TransferField f = sphereTransfer(3, glm::dvec3(1.0));
    for (const double far : {10.0, 1e6}) {
        prt::ObjectPose pose;
        pose.translation = {far, 0.0, 0.0};
        for (const int points : {1, 8}) {
            prt::ProbeLightingOptions o;
            o.sample = plain();
            o.samplePoints = points;
            std::vector<glm::vec3> out(f.vertexCount());
            prt::shade(f, prt::lightObject(probes, f, pose, o), out);
            for (const glm::vec3& e : out) ASSERT_NEAR(e.x, 2.25, kQuadrature * 2.25) << "the edge at x = 1.5: 1.5 + 0.75, " << far << " m out";
            o.sample.outside = runtime::Outside::Fade;
            prt::shade(f, prt::lightObject(probes, f, pose, o), out);
            for (const glm::vec3& e : out) ASSERT_EQ(e, glm::vec3(0.0f)) << "faded to the black fallback";
        }
    }
}

TEST(PrtLighting, BadPosesAndSampleCountsAreRefused) {
    const runtime::ProbeVolume probes(skyField([](const glm::dvec3&) { return glm::vec3(1.0f); }));
    const prt::TransferField f = sphereTransfer(3, glm::dvec3(0.5));
    const auto message = [&](const prt::ObjectPose& pose, int points) {
        prt::ProbeLightingOptions o;
        o.samplePoints = points;
        try {
            (void)prt::lightObject(probes, f, pose, o);
        } catch (const InvalidArgument& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    prt::ObjectPose pose;
    EXPECT_EQ(message(pose, 1), "");
    EXPECT_NE(message(pose, 4).find("sample points: expected 1 or 8, got 4"), std::string::npos);
    pose.scale = 0.0;
    EXPECT_NE(message(pose, 1).find("scale: expected a finite number > 0"), std::string::npos);
    pose.scale = 1.0;
    pose.rotation = glm::dmat3(-1.0);
    EXPECT_NE(message(pose, 1).find("rotation: expected a proper rotation"), std::string::npos);
    pose.rotation = glm::dmat3(2.0);
    EXPECT_NE(message(pose, 1).find("rotation: expected a proper rotation"), std::string::npos);
    pose.rotation = glm::dmat3(1.0);
    pose.translation.x = std::nan("");
    EXPECT_NE(message(pose, 1).find("translation: expected finite numbers"), std::string::npos);
}
