// The bake's stages on their own (nimbus/bake/*.h): the lattice plan, relocation, dilation
// and the capture gradient against closed forms, without a whole bake around them.
#include "bake_fixture.h"
#include "scene_builders.h"

#include <nimbus/bake/bake.h>
#include <nimbus/bake/error_estimate.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/reference/path_tracer.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <string>

using namespace nimbus;

namespace {

// A solid box [−0.45, 0.45]³ (outward faces) under a constant sky.
scene::Scene solidBox() {
    scene::Scene s;
    s.materials.push_back(test::material("grey", glm::dvec3(0.5)));
    s.meshes.push_back(test::boxMesh(glm::dvec3(-0.45), glm::dvec3(0.45), false, 0));
    s.environment.type = scene::EnvironmentType::Constant;
    s.environment.radiance = glm::dvec3(1.0);
    return s;
}

cubemap::CaptureOptions captureOptions() {
    cubemap::CaptureOptions co;
    co.resolution = 8;
    return co;
}

bool insideBox(const glm::dvec3& p, double h) { return std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}) < h; }

// Distance from p to triangle abc (Ericson, Real-Time Collision Detection, 5.1.5).
double distanceToTriangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
    const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return glm::length(p - a);
    const glm::dvec3 bp = p - b;
    const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return glm::length(p - b);
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return glm::length(p - (a + d1 / (d1 - d3) * ab));
    const glm::dvec3 cp = p - c;
    const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return glm::length(p - c);
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return glm::length(p - (a + d2 / (d2 - d6) * ac));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) return glm::length(p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b)));
    const double denom = 1.0 / (va + vb + vc);
    return glm::length(p - (a + ab * (vb * denom) + ac * (vc * denom)));
}

} // namespace

TEST(LatticePlan, CentresTheCellsOnTheDomain) {
    scene::Bounds domain;
    domain.extend(glm::dvec3(-1.0, 0.0, 2.0));
    domain.extend(glm::dvec3(1.0, 0.5, 2.25));
    bake::BakeOptions o = test::bakeOptions(0.5, 8, 0);
    o = o.resolved(domain);
    const lattice::LatticeLayout l = bake::planLattice(domain, o);
    EXPECT_EQ(l.dims, glm::ivec3(4, 1, 1)); // ⌈2/0.5⌉, ⌈0.5/0.5⌉, ⌈0.25/0.5⌉ → at least 1
    // Cell centres: the first probe half a cell inside the domain, the lattice centred on it.
    EXPECT_DOUBLE_EQ(l.origin.x, -0.75);
    EXPECT_DOUBLE_EQ(l.origin.y, 0.25);
    EXPECT_DOUBLE_EQ(l.origin.z, 2.125);
    EXPECT_EQ(bake::countProbes(l, {glm::ivec3(0)}), 4u); // one brick, padded to 4×4×4
}

// A lattice above the probe limit is refused with the option's own name, not a flag.
TEST(LatticePlan, RefusesTooManyProbesNamingTheOption) {
    scene::Bounds domain;
    domain.extend(glm::dvec3(0.0));
    domain.extend(glm::dvec3(100.0));
    bake::BakeOptions o = test::bakeOptions(0.1, 8, 0); // 10⁹ probes
    try {
        (void)bake::planLattice(domain, o.resolved(domain));
        FAIL() << "expected InvalidArgument";
    } catch (const InvalidArgument& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("BakeOptions::spacing"), std::string::npos) << m;
        EXPECT_EQ(m.find("--"), std::string::npos) << m;
    }
}

// A probe in free space is left where it is; one just inside a solid's face moves out
// through the nearest face; one deep inside (nearest face beyond half a spacing) stays
// invalid.
TEST(Relocate, ProbeInsideABoxMovesOut) {
    const test::TracedScene box(solidBox());
    const cubemap::CaptureOptions co = captureOptions();
    constexpr double kSpacing = 0.5, kThreshold = 0.25;

    const glm::dvec3 free(0.0, 0.8, 0.0);
    bake::Relocation r = bake::relocate(box.tracer, free, cubemap::renderCubeMap(box.tracer, free, co), co, kSpacing, kThreshold);
    EXPECT_TRUE(r.valid);
    EXPECT_FALSE(r.relocated);
    EXPECT_EQ(r.position, free);
    EXPECT_EQ(r.extraRays, 0u);

    const glm::dvec3 shallow(0.3, 0.1, 0.0); // 0.15 m inside the +X face
    const cubemap::Capture inside = cubemap::renderCubeMap(box.tracer, shallow, co);
    ASSERT_GT(inside.backFaceFraction(), 0.99);
    r = bake::relocate(box.tracer, shallow, inside, co, kSpacing, kThreshold);
    EXPECT_TRUE(r.valid);
    EXPECT_TRUE(r.relocated);
    EXPECT_FALSE(insideBox(r.position, 0.45)) << r.position.x << " " << r.position.y << " " << r.position.z;
    EXPECT_GT(r.position.x, 0.45); // through the nearest face
    // The step is the face's distance plus 5% of the spacing, along a texel direction.
    EXPECT_LT(glm::length(r.position - shallow), 0.5 * kSpacing);
    EXPECT_LE(r.capture.backFaceFraction(), kThreshold);
    EXPECT_GT(r.extraRays, 0u);

    const glm::dvec3 deep(0.0, 0.0, 0.0); // 0.45 m from every face > 0.5 × 0.5 m
    r = bake::relocate(box.tracer, deep, cubemap::renderCubeMap(box.tracer, deep, co), co, kSpacing, kThreshold);
    EXPECT_FALSE(r.valid);
    EXPECT_FALSE(r.relocated);
    EXPECT_EQ(r.position, deep);
}

// An invalid probe between valid ones takes their mean; one with no usable neighbour at
// first is filled in a later round.
TEST(Dilate, FillsFromValidNeighbours) {
    lattice::ProbeField f;
    f.order = 1;
    f.layout.dims = {4, 1, 1};
    f.allocate({glm::ivec3(0)});
    std::vector<std::size_t> probes;
    for (int x = 0; x < 4; ++x) probes.push_back(std::size_t(f.probeIndex({x, 0, 0})));
    const float values[4] = {1.0f, 0.0f, 0.0f, 5.0f};
    for (int x = 0; x < 4; ++x) {
        f.shOf(probes[std::size_t(x)])[0] = values[x];
        f.flags[probes[std::size_t(x)]] = x == 0 ? lattice::kProbeValid : 0; // only the first is valid
    }
    EXPECT_EQ(bake::dilate(f, probes), 3u);
    EXPECT_FLOAT_EQ(f.shOf(probes[1])[0], 1.0f); // round 1: its one valid neighbour
    EXPECT_FLOAT_EQ(f.shOf(probes[2])[0], 1.0f); // round 2: from the probe filled in round 1
    EXPECT_FLOAT_EQ(f.shOf(probes[3])[0], 1.0f);
    for (std::size_t k = 1; k < 4; ++k) EXPECT_TRUE(f.flags[probes[k]] & lattice::kProbeFilled);
}

// The capture gradient of a point light (intensity I at L) against the analytic derivative
// of its closed-form SH, c_i(x) = I Y_i(ω) / r² with ω = (L − x)/r:
//   ∇c_00    = I Y_00 · 2ω / r³
//   ∇c_1m    = ±I √(3/4π) (3 ω_a ω − e_a) / r³   (a = y, z, x for m = −1, 0, 1; minus for m ≠ 0)
// The bake differentiates the delta light by central differences of step h = 0.01 × spacing:
// their truncation error is (h/r)² times the third derivative's scale, about 1e-4 relative
// here, stored in float (1e-7). Bound: 1e-3 of the largest gradient component.
TEST(CaptureGradient, PointLightMatchesTheAnalyticDerivative) {
    scene::Scene s;
    s.materials.push_back(test::material("black", glm::dvec3(0.0)));
    s.meshes.push_back(test::boxMesh(glm::dvec3(20.0), glm::dvec3(20.1), false, 0)); // far and black
    s.probeVolumes.push_back({glm::dvec3(-1.0), glm::dvec3(1.0)});
    scene::Light light;
    light.type = scene::LightType::Point;
    light.position = glm::dvec3(0.3, 1.7, -0.4);
    light.intensity = glm::dvec3(1.0, 2.0, 3.0);
    s.lights.push_back(light);
    const test::TracedScene ts(std::move(s));

    bake::BakeOptions o = test::bakeOptions(0.5, 8, 0);
    o.order = 2;
    o.gradients = bake::GradientKind::Capture;
    o.measuredGradients = false; // every probe's gradient is checked
    bake::BakeReport report;
    const lattice::ProbeField f = bake::bake(ts.tracer, o, report);
    ASSERT_TRUE(f.hasGradients);

    const double k1 = std::sqrt(3.0 / (4.0 * kPi)), y00 = 0.5 / std::sqrt(kPi);
    std::size_t checked = 0;
    for (std::size_t i = 0; i < f.probeCapacity(); ++i) {
        if (!f.inLattice(i)) continue;
        const glm::dvec3 x = bake::probePosition(f, i);
        const glm::dvec3 d = light.position - x;
        const double r = glm::length(d);
        const glm::dvec3 w = d / r;
        // [coefficient] → gradient per unit intensity.
        const glm::dvec3 expected[4] = {y00 * 2.0 * w / (r * r * r),
                                        -k1 * (3.0 * w.y * w - glm::dvec3(0, 1, 0)) / (r * r * r),
                                        k1 * (3.0 * w.z * w - glm::dvec3(0, 0, 1)) / (r * r * r),
                                        -k1 * (3.0 * w.x * w - glm::dvec3(1, 0, 0)) / (r * r * r)};
        double scale = 0.0;
        for (const glm::dvec3& e : expected) scale = std::max({scale, std::abs(e.x), std::abs(e.y), std::abs(e.z)});
        const float* g = f.gradientOf(i);
        for (int k = 0; k < 4; ++k)
            for (int ch = 0; ch < 3; ++ch)
                for (int axis = 0; axis < 3; ++axis)
                    EXPECT_NEAR(double(g[9 * k + 3 * ch + axis]), light.intensity[ch] * expected[k][axis], 1e-3 * light.intensity[ch] * scale)
                        << "probe " << i << " coefficient " << k << " channel " << ch << " axis " << axis;
        ++checked;
    }
    EXPECT_EQ(checked, 64u);
}

// The error points are where receivers are: on two_rooms (a doorway between two rooms, a
// lamp) every group gets its share, each point satisfies its group's definition and lies in
// free space at least kErrorPointClearance from every surface, and the same seed gives the
// same points (320 of them: enough that, without the clearance, some lie within it — measured
// 18). The clearance is tested along the 96 directions of a 6×4² capture, one of which is
// within 26° of any plane's normal (the worst is a cube corner's direction), so a wall is at
// least cos 26° ≈ 0.90 of it away; kClearanceQuadrature leaves room below that. (Beside a
// convex edge the rays can pass by; the seed's points are not there.)
TEST(ErrorPoints, EveryGroupWhereItsReceiversAre) {
    constexpr double kClearanceQuadrature = 0.85;
    const test::TracedScene s("two_rooms");
    bake::BakeOptions o = test::bakeOptions(0.3, 8, 1);
    o.errorPoints = 0;
    const lattice::ProbeField field = test::bakeField(s.tracer, o);
    const bake::ErrorPoints pts = bake::makeErrorPoints(s.tracer, field, 320, 16, 5);
    ASSERT_EQ(pts.points.size(), 320u);
    int counts[bake::kErrorGroups] = {};
    auto freeDistance = [&](const glm::dvec3& p, const glm::dvec3& d) { return s.tracer.freeDistance(p, d); };
    for (std::size_t k = 0; k < pts.points.size(); ++k) {
        const glm::dvec3 p = pts.points[k];
        ++counts[int(pts.groups[k])];
        EXPECT_NEAR(glm::length(pts.normals[k]), 1.0, 1e-12);
        cubemap::CaptureOptions test;
        test.resolution = 4;
        EXPECT_EQ(cubemap::renderCubeMap(s.tracer, p, test).backFaceFraction(), 0.0) << "point " << k << " is not in free space";
        double clearance = 1e9; // the nearest point of any triangle, by brute force
        for (const scene::Mesh& m : s.scene.meshes)
            for (const glm::uvec3& t : m.triangles)
                clearance = std::min(clearance, distanceToTriangle(p, glm::dvec3(m.positions[t.x]), glm::dvec3(m.positions[t.y]), glm::dvec3(m.positions[t.z])));
        EXPECT_GE(clearance, kClearanceQuadrature * bake::kErrorPointClearance) << "point " << k;
        switch (pts.groups[k]) {
        case bake::ErrorGroup::NearSurface: EXPECT_LE(clearance, 0.30 + 1e-6) << "point " << k; break; // within 30 cm of a surface
        case bake::ErrorGroup::Doorway: {
            const double wx = freeDistance(p, {1, 0, 0}) + freeDistance(p, {-1, 0, 0});
            const double wz = freeDistance(p, {0, 0, 1}) + freeDistance(p, {0, 0, -1});
            EXPECT_TRUE((wx < 1.3 && wz > 2.5) || (wz < 1.3 && wx > 2.5)) << "point " << k << ": widths " << wx << ", " << wz;
            break;
        }
        case bake::ErrorGroup::UnderLight: {
            double nearest = 1e9;
            for (const scene::Light& l : s.scene.lights)
                if (l.type == scene::LightType::Point || l.type == scene::LightType::Spot) nearest = std::min(nearest, glm::length(p - l.position));
                else if (l.type == scene::LightType::Sphere) nearest = std::min(nearest, glm::length(p - l.center) - l.radius);
                else if (l.type == scene::LightType::Rect)
                    nearest = std::min(nearest, glm::length(p - (l.corner + 0.5 * (l.edgeU + l.edgeV))) - 0.5 * glm::length(l.edgeU + l.edgeV));
            EXPECT_LT(nearest, 1.5 + 1e-9) << "point " << k;
            break;
        }
        case bake::ErrorGroup::Open: break;
        }
    }
    // Round robin: the groups the scene has share the points evenly.
    for (int g = 0; g < bake::kErrorGroups; ++g) EXPECT_EQ(counts[g], 80) << bake::errorGroupName(bake::ErrorGroup(g));
    const bake::ErrorPoints again = bake::makeErrorPoints(s.tracer, field, 320, 16, 5);
    EXPECT_EQ(again.points, pts.points);
    // The estimate reports every group, worst first, and the overall mean is theirs weighted.
    const bake::ErrorEstimate e = bake::estimateError(field, pts, {false, false});
    ASSERT_EQ(e.groups.size(), 4u);
    double weighted = 0.0;
    for (std::size_t g = 0; g < e.groups.size(); ++g) {
        if (g > 0) {
            EXPECT_GE(e.groups[g - 1].mean, e.groups[g].mean);
        }
        weighted += e.groups[g].mean * double(e.groups[g].points) / double(pts.points.size());
    }
    EXPECT_NEAR(weighted, e.mean, 1e-12 * std::max(1.0, e.mean));
}

// The reference is sampled further where it is noisy: with 64 paths a point whose noise is
// above kReferenceNoiseTarget (relative to its floored irradiance) gets more paths, doubling
// up to kReferenceSampleGrowth times, and ends quieter; one below it keeps its first estimate
// bit for bit. Noise here is the estimate's own standard error, itself an estimate: at the
// cap (16× the paths) it is a quarter of the first, within kNoiseOfNoise.
TEST(ErrorPoints, NoisyReferencesAreSampledFurther) {
    const test::TracedScene s("cornell_box");
    bake::BakeOptions o = test::bakeOptions(0.12, 8, 1);
    o.errorPoints = 0;
    const lattice::ProbeField field = test::bakeField(s.tracer, o);
    constexpr std::uint64_t kSamples = 64, kSeed = 9;
    const bake::ErrorPoints pts = bake::makeErrorPoints(s.tracer, field, 16, kSamples, kSeed);
    bake::ErrorPoints first = pts;
    reference::ReferenceOptions ro;
    ro.samples = kSamples;
    ro.seed = kSeed;
    for (std::size_t k = 0; k < pts.points.size(); ++k) {
        const reference::IrradianceEstimate e = reference::irradiance(s.tracer, pts.points[k], pts.normals[k], ro);
        first.reference[k] = e.mean;
        first.referenceError[k] = e.standardError;
    }
    const double floor = bake::errorFloor(first);
    auto noise = [&](const bake::ErrorPoints& p, std::size_t k) { return bake::referenceNoise(p.referenceError[k], p.reference[k], floor); };
    constexpr double kNoiseOfNoise = 2.0; // a standard error from 64 paths of a bright, small light varies by tens of percent
    int resampled = 0;
    for (std::size_t k = 0; k < pts.points.size(); ++k) {
        const double before = noise(first, k), after = noise(pts, k);
        if (before <= bake::kReferenceNoiseTarget) {
            EXPECT_EQ(pts.reference[k], first.reference[k]) << "point " << k << " was quiet enough";
            continue;
        }
        ++resampled;
        EXPECT_NE(pts.reference[k], first.reference[k]) << "point " << k;
        EXPECT_LE(after, std::max(bake::kReferenceNoiseTarget * kNoiseOfNoise, kNoiseOfNoise * before / std::sqrt(double(bake::kReferenceSampleGrowth))))
            << "point " << k << ": noise " << before << " -> " << after;
    }
    EXPECT_GT(resampled, 8) << "64 paths are too few for most points";
}
