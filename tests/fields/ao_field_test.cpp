// Ambient-occlusion fields: the cap integral against closed forms, the table against the
// integral, a sphere's field against its exact solid angle and AO (for a sphere the cap
// model is exact, so only the fit and the sampling err), placements, several occluders and
// the torus against the ray-traced reference, the extremes, determinism and the file.
#include "test_data.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/core/sampling.h>
#include <nimbus/fields/ao_field.h>
#include <nimbus/fields/shapes.h>
#include <nimbus/sh/projection.h>
#include <nimbus/sh/rotation.h>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <cstring>
#include <fstream>

using namespace nimbus;

namespace {


double sphereSolidAngle(double r, double R) { return 2 * kPi * (1 - std::sqrt(std::max(0.0, 1 - (R / r) * (R / r)))); }

// The exact AO of a sphere (centre c, radius R) at p with normal n: a cap, so the integral.
double sphereOcclusion(const glm::dvec3& c, double R, const glm::dvec3& p, const glm::dvec3& n) {
    const glm::dvec3 d = c - p;
    const double r = glm::length(d);
    return fields::capOcclusion(sphereSolidAngle(r, R), glm::dot(n, d / r));
}

const fields::AoField& unitSphereField() {
    static const fields::AoField f = [] {
        fields::AoFieldOptions o;
        o.resolution = 8;
        o.radialSamples = 12;
        o.rays = 1024;
        return fields::AoField::bake(fields::sphereMesh(glm::dvec3(0.0), 1.0, 4), o);
    }();
    return f;
}

} // namespace

// θ = 0: (1/π) · 2π ∫₀^α cos t sin t dt = sin² α up to α = π/2, then 1 (the cap covers the
// hemisphere). A full sphere occludes everything; a hemisphere around n occludes all of it,
// one at right angles to n half (by symmetry); a cap entirely below the horizon nothing.
// kQuadrature: 32-point Gauss–Legendre on pieces split at the horizon crossings, where the
// integrand has square-root end-point behaviour (1e-8 measured).
TEST(CapOcclusion, ClosedForms) {
    constexpr double kQuadrature = 1e-7;
    for (double alpha : {1e-3, 0.1, 0.7, kPi / 2, 2.0, 3.0}) {
        const double omega = 2 * kPi * (1 - std::cos(alpha));
        const double want = alpha <= kPi / 2 ? std::sin(alpha) * std::sin(alpha) : 1.0;
        EXPECT_NEAR(fields::capOcclusion(omega, 1.0), want, kQuadrature) << alpha;
    }
    for (double c : {-1.0, -0.3, 0.0, 0.5, 1.0}) EXPECT_NEAR(fields::capOcclusion(4 * kPi, c), 1.0, kQuadrature);
    EXPECT_NEAR(fields::capOcclusion(2 * kPi, 1.0), 1.0, kQuadrature);
    EXPECT_NEAR(fields::capOcclusion(2 * kPi, 0.0), 0.5, kQuadrature);
    EXPECT_NEAR(fields::capOcclusion(2 * kPi, -1.0), 0.0, kQuadrature);
    const double alpha = 0.4; // axis 0.5 rad below the horizon: the whole cap is below it
    EXPECT_EQ(fields::capOcclusion(2 * kPi * (1 - std::cos(alpha)), std::cos(kPi / 2 + alpha + 0.1)), 0.0);
    EXPECT_EQ(fields::capOcclusion(0.0, 1.0), 0.0);
}

// The 64 × 64 table against the integral on a finer grid, grazing and polar elevations
// included. kTable: bilinear error of a 64-bin grid on a function whose curvature peaks near
// the horizon.
TEST(CapOcclusion, TableMatchesTheIntegral) {
    constexpr double kTable = 3e-3;
    const fields::CapOcclusionTable& t = fields::capTable();
    double worst = 0.0;
    for (int i = 0; i <= 200; ++i)
        for (int j = 0; j <= 200; ++j) {
            const double omega = 4 * kPi * i / 200, c = -1 + 2.0 * j / 200;
            const double got = t.lookup(omega, c);
            ASSERT_GE(got, 0.0);
            ASSERT_LE(got, 1.0);
            worst = std::max(worst, std::abs(got - fields::capOcclusion(omega, c)));
        }
    std::printf("cap table 64 x 64: max error %.2e\n", worst);
    EXPECT_LT(worst, kTable);
}

// A sphere's field against its exact solid angle and AO from just outside its surface to
// the fade. kSolidAngle (relative): the fitted 1/(a r² + b r + c) cannot follow the
// square-root behaviour of 2π(1 − √(1 − R²/r²)) at the surface; measured 3.6% at r ≈ 1.1 R,
// plus the 5120-triangle mesh (0.2% smaller than the sphere). kSphereAo: the AO error that
// follows, at every elevation (measured 0.017).
TEST(AoField, SphereMatchesClosedForm) {
    constexpr double kSolidAngle = 0.05, kSphereAo = 0.025;
    const fields::AoField& f = unitSphereField();
    SplitMix64 rng(3);
    double worstOmega = 0.0, worstAo = 0.0;
    for (int s = 0; s < 2000; ++s) {
        const glm::dvec3 w = uniformSphereDirection(rng);
        const double r = 1.05 + (0.8 * f.outerRadius() - 1.05) * std::pow(rng.uniform(), 3.0);
        const glm::dvec3 p = r * w, n = uniformSphereDirection(rng);
        const fields::Cap cap = f.cap(p);
        const double exact = sphereSolidAngle(r, 1.0);
        worstOmega = std::max(worstOmega, std::abs(cap.solidAngle - exact) / exact);
        EXPECT_GT(glm::dot(cap.axis, -w), 0.999) << "axis at r = " << r;
        worstAo = std::max(worstAo, std::abs(f.occlusion(p, n) - sphereOcclusion(glm::dvec3(0.0), 1.0, p, n)));
    }
    std::printf("sphere field 6x8x8: max solid-angle error %.2f%%, max AO error %.4f\n", 100 * worstOmega, worstAo);
    EXPECT_LT(worstOmega, kSolidAngle);
    EXPECT_LT(worstAo, kSphereAo);
}

// One field, placed anywhere: translated, rotated and uniformly scaled instances give the
// exact AO of the sphere they put in the world (same bound as above).
TEST(AoField, PlacementsAreSimilarities) {
    constexpr double kSphereAo = 0.025;
    const fields::AoField& f = unitSphereField();
    SplitMix64 rng(4);
    for (int s = 0; s < 200; ++s) {
        fields::AoInstance inst{&f, {}};
        inst.placement.rotation = sh::rotationAboutAxis(uniformSphereDirection(rng), 2 * kPi * rng.uniform());
        inst.placement.translation = glm::dvec3(rng.uniform(), rng.uniform(), rng.uniform()) * 10.0 - 5.0;
        inst.placement.scale = 0.1 + 3 * rng.uniform();
        const double R = inst.placement.scale;
        const glm::dvec3 c = inst.placement.translation;
        const glm::dvec3 p = c + R * (1.1 + 4 * rng.uniform()) * uniformSphereDirection(rng);
        const glm::dvec3 n = uniformSphereDirection(rng);
        ASSERT_NEAR(fields::ambientOcclusion(std::span(&inst, 1), p, n), sphereOcclusion(c, R, p, n), kSphereAo) << s;
    }
}

// A torus on a receiver plane, and two spheres side by side, against the ray-traced
// reference (4,096 rays a point: noise 0.008). kTorusMean / kTorusMax: measured 0.009 /
// 0.109 at 6 × 16² texels; the maximum is under the hole, where the occluded directions form
// a ring around the zenith and the cap model, centred on their mean direction, puts its
// occlusion where the sky is open (the method's known limit, docs/fields.md). kPairMax: the
// multiplicative rule lies between max(a, b) and a + b up to the sphere fit error.
TEST(AoField, TorusAndPairAgainstRayTracedReference) {
    constexpr double kTorusMean = 0.015, kTorusMax = 0.15, kPairMax = 0.025;
    fields::AoFieldOptions o;
    o.resolution = 16;
    o.rays = 512;
    const scene::Mesh torus = fields::torusMesh(glm::dvec3(0.0), 1.0, 0.35, 48, 24);
    fields::AoBakeReport rep;
    const fields::AoField f = fields::AoField::bake(torus, o, &rep);
    std::printf("torus field 6x16x16: %.2f s, %llu rays, fit error mean %.4f max %.4f (of 4pi), %zu bytes\n", rep.seconds,
                static_cast<unsigned long long>(rep.rays), rep.meanFitError, rep.maxFitError, f.bytes());
    fields::AoInstance inst{&f, {}};
    inst.placement.translation = glm::dvec3(0.0, 1.0, 0.0); // tilted tube's lowest point 0.35 above the plane
    inst.placement.rotation = sh::rotationAboutAxis(glm::dvec3(1, 0, 0), 0.3);
    scene::Scene world;
    world.materials.push_back(scene::Material{"m", glm::dvec3(0.5), glm::dvec3(0.0), nullptr, ""});
    world.meshes.push_back(fields::placeMesh(torus, inst.placement));
    const scene::RayTracer tracer(world);
    double sum = 0.0, worst = 0.0;
    int count = 0;
    for (int i = -12; i <= 12; ++i)
        for (int j = -12; j <= 12; ++j) {
            const glm::dvec3 p(0.25 * i, 0.0, 0.25 * j), n(0, 1, 0);
            const double ref = fields::rayTracedOcclusion(tracer, p, n, 4096, std::uint64_t(count));
            const double got = fields::ambientOcclusion(std::span(&inst, 1), p, n);
            sum += std::abs(got - ref);
            worst = std::max(worst, std::abs(got - ref));
            ++count;
        }
    std::printf("torus on a plane, 625 points: mean |error| %.4f, max %.4f\n", sum / count, worst);
    EXPECT_LT(sum / count, kTorusMean);
    EXPECT_LT(worst, kTorusMax);

    // Two unit spheres 2.6 apart, 0.3 above the plane.
    const fields::AoField& s = unitSphereField();
    std::vector<fields::AoInstance> pair{{&s, {}}, {&s, {}}};
    pair[0].placement.translation = glm::dvec3(-1.3, 1.3, 0.0);
    pair[1].placement.translation = glm::dvec3(1.3, 1.3, 0.0);
    double worstPair = 0.0;
    for (int i = -20; i <= 20; ++i) {
        const glm::dvec3 p(0.2 * i, 0.0, 0.1 * i), n(0, 1, 0);
        const double a = sphereOcclusion(pair[0].placement.translation, 1.0, p, n);
        const double b = sphereOcclusion(pair[1].placement.translation, 1.0, p, n);
        // The exact union is at most a + b and at least max(a, b).
        const double got = fields::ambientOcclusion(pair, p, n);
        worstPair = std::max({worstPair, got - (a + b), std::max(a, b) - got});
    }
    EXPECT_LT(worstPair, kPairMax);
}

// Stability: receivers inside the bounding sphere and inside the mesh, at the centre, at and
// beyond the outer radius, grazing and polar normals, 100 overlapping occluders: finite, in
// [0, 1]; and no step along a path that crosses cube faces, the fitted range and the fade.
TEST(AoField, ExtremesStayBoundedAndContinuous) {
    const fields::AoField& f = unitSphereField();
    SplitMix64 rng(5);
    for (int s = 0; s < 5000; ++s) {
        const glm::dvec3 w = uniformSphereDirection(rng);
        const double r = std::pow(rng.uniform(), 2.0) * 1.2 * f.outerRadius();
        glm::dvec3 n = uniformSphereDirection(rng);
        if (s % 3 == 0) n = glm::normalize(glm::cross(w, n)); // grazing to the field direction
        const double a = f.occlusion(r * w, n);
        ASSERT_TRUE(std::isfinite(a));
        ASSERT_GE(a, 0.0);
        ASSERT_LE(a, 1.0);
    }
    EXPECT_EQ(f.occlusion(glm::dvec3(0.0), glm::dvec3(0, 1, 0)), 1.0);
    EXPECT_EQ(f.occlusion(glm::dvec3(f.outerRadius(), 0, 0), glm::dvec3(-1, 0, 0)), 0.0);

    std::vector<fields::AoInstance> many(100, fields::AoInstance{&f, {}});
    for (auto& inst : many) {
        inst.placement.translation = glm::dvec3(rng.uniform(), rng.uniform(), rng.uniform()) * 4.0 - 2.0;
        inst.placement.scale = 0.2 + 0.5 * rng.uniform();
    }
    for (int s = 0; s < 500; ++s) {
        const glm::dvec3 p = glm::dvec3(rng.uniform(), rng.uniform(), rng.uniform()) * 8.0 - 4.0;
        const double a = fields::ambientOcclusion(many, p, uniformSphereDirection(rng));
        ASSERT_TRUE(std::isfinite(a));
        ASSERT_GE(a, 0.0);
        ASSERT_LE(a, 1.0);
    }

    // A straight path from inside the sphere out past the outer radius, diagonal so that it
    // crosses face edges: adjacent samples 0.01 apart differ by no more than kStep (the
    // exact AO's own slope there is below 0.01 per step near the surface).
    constexpr double kStep = 0.02;
    const glm::dvec3 from(0.3, 0.2, 0.1), dir = glm::normalize(glm::dvec3(1.0, 1.0, 0.97));
    const glm::dvec3 n = glm::normalize(glm::dvec3(-1, -0.2, 0.3));
    double prev = f.occlusion(from, n), worst = 0.0;
    for (int k = 1; k < 1200; ++k) {
        const double a = f.occlusion(from + 0.01 * k * dir, n);
        worst = std::max(worst, std::abs(a - prev));
        prev = a;
    }
    EXPECT_LT(worst, kStep);
}

TEST(AoField, BitIdenticalForAnyThreadCount) {
    fields::AoFieldOptions o;
    o.resolution = 4;
    o.rays = 64;
    const scene::Mesh m = fields::torusMesh(glm::dvec3(0.1, 0.0, 0.0), 1.0, 0.3, 24, 12);
    auto bakeWith = [&](int threads) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
        return fields::AoField::bake(m, o);
    };
    const fields::AoField a = bakeWith(1), b = bakeWith(2);
    ASSERT_EQ(a.texels().size(), b.texels().size());
    EXPECT_EQ(std::memcmp(a.texels().data(), b.texels().data(), a.bytes()), 0);
}

TEST(AoField, FileRoundTripAndErrors) {
    const fields::AoField& f = unitSphereField();
    const auto dir = test::scratchDir("ao_field");
    const auto file = dir / "sphere.naof";
    f.write(file);
    const fields::AoField g = fields::AoField::read(file);
    EXPECT_EQ(g.resolution(), f.resolution());
    EXPECT_EQ(g.outerRadius(), f.outerRadius());
    EXPECT_EQ(std::memcmp(g.texels().data(), f.texels().data(), f.bytes()), 0);

    auto expectError = [&](const std::vector<char>& bytes, const std::string& fragment) {
        const auto bad = dir / "bad.naof";
        std::ofstream(bad, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
        try {
            fields::AoField::read(bad);
            FAIL() << "expected an error with " << fragment;
        } catch (const FileError& e) {
            EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("bad.naof"), std::string::npos) << e.what();
        }
    };
    std::ifstream in(file, std::ios::binary);
    const std::vector<char> good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    expectError(std::vector<char>(good.begin(), good.begin() + 20), "expected an AO field");
    std::vector<char> magic = good;
    magic[0] = 'X';
    expectError(magic, "magic");
    std::vector<char> flipped = good;
    flipped[100] ^= 1;
    expectError(flipped, "checksum");
    std::vector<char> truncated(good.begin(), good.end() - 4);
    expectError(truncated, "size");
    EXPECT_THROW(fields::AoField::read(dir / "missing.naof"), FileError);
    // Bad options and meshes.
    fields::AoFieldOptions o;
    o.resolution = 0;
    EXPECT_THROW(fields::AoField::bake(fields::sphereMesh(glm::dvec3(0.0), 1.0, 1), o), InvalidArgument);
    EXPECT_THROW(fields::AoField::bake(scene::Mesh{}, fields::AoFieldOptions{}), InvalidArgument);
}
