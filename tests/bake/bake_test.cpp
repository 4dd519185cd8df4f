// The probe bake against closed forms and the reference: the furnace, the Cornell box,
// determinism across thread counts, probes inside solids, light leaks, exports.
#include "bake_fixture.h"
#include "scene_builders.h"
#include "test_data.h"

#include <nimbus/bake/bake.h>
#include <nimbus/bake/capture_pass.h>
#include <nimbus/bake/distribution.h>
#include <nimbus/core/constants.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/core/random.h>
#include <nimbus/reference/path_tracer.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

using namespace nimbus;

namespace {

// A surface hit at `p` on a floor facing +y.
scene::Hit upwardHit(const glm::dvec3& p) {
    scene::Hit h;
    h.kind = scene::HitKind::Surface;
    h.position = p;
    h.geometricNormal = h.shadingNormal = glm::dvec3(0, 1, 0);
    h.frontFace = true;
    return h;
}

bake::BakeOptions furnaceOptions() {
    bake::BakeOptions o = test::bakeOptions(0.5, 8, 80);
    o.tolerance = 2e-4;
    return o;
}
} // namespace

// A closed box of albedo ρ emitting Le = 1: E = π/(1−ρ) everywhere inside. The bake must land
// within 1% (the bound) — the tolerance stops it once the remaining geometric tail
// ρ^(k+1)/(1−ρ) is below that — and its residual must fall by about ρ per pass.
TEST(Bake, FurnaceConvergesToClosedForm) {
    for (double rho : {0.5, 0.9}) {
        const scene::Scene s = test::furnace(rho, 1.0);
        const scene::RayTracer t(s);
        bake::BakeReport r;
        const lattice::ProbeField f = bake::bake(t, furnaceOptions(), r);
        const double expected = kPi / (1.0 - rho);
        EXPECT_TRUE(r.converged) << rho;
        EXPECT_EQ(r.invalidProbes, 0u);
        for (const glm::dvec3 p : {glm::dvec3(0.0), glm::dvec3(0.6, -0.7, 0.2), glm::dvec3(-0.9, 0.9, -0.9)})
            for (const glm::dvec3 n : {glm::dvec3(0, 1, 0), glm::dvec3(-1, 0, 0), glm::normalize(glm::dvec3(1, -1, 2))}) {
                const glm::dvec3 e = bake::sampleIrradiance(f, p, n, {});
                EXPECT_NEAR(e.x, expected, 0.01 * expected) << "rho " << rho;
            }
        // Residual ratios in the late passes: r_{k+1}/r_k → ρ.
        ASSERT_GE(r.passes.size(), 6u);
        const std::size_t k = r.passes.size() - 2;
        const double ratio = r.passes[k + 1].residual / r.passes[k].residual;
        std::printf("[ measure  ] furnace rho=%.1f: %zu passes, E %.5f (closed form %.5f), last residual ratio %.3f\n", rho,
                    r.passes.size(), bake::sampleIrradiance(f, glm::dvec3(0.0), {0, 1, 0}, {}).x, expected, ratio);
        EXPECT_NEAR(ratio, rho, 0.05) << rho;
    }
}

// Note [Near-field gather]: the cosine-weighted fraction of a hit's hemisphere that meets a
// surface within one gather spacing, in closed form. An open floor: 0. The floor of a closed
// box smaller than the range: 1, every ray. A floor point at the foot of a wall much larger
// than the range: the wall's half-space holds exactly half of the cosine-weighted hemisphere.
// Per hit the estimate is one of 0, ¼, ½, ¾, 1 (2×2 stratified rays); over kHits hits along
// the wall its mean has a standard error of at most ¼/√kHits = 0.0125, and kHalfTolerance =
// 0.05 is 4 of those (the sliver of directions whose ray leaves the floor just below the
// wall's foot and passes under it is ~1e-3 of the hemisphere).
TEST(Bake, NearFieldOcclusionInClosedForm) {
    scene::Scene s;
    s.materials.push_back(test::material("plaster", glm::dvec3(0.7)));
    s.meshes.push_back(test::boxMesh({-20, -1, -20}, {20, 0, 20}, false, 0)); // the floor, y = 0 up
    s.meshes.push_back(test::boxMesh({-20, 0, 0}, {20, 10, 1}, false, 0));    // a wall, its face at z = 0
    s.meshes.push_back(test::boxMesh({-10, 0, -10}, {-9.5, 0.5, -9.5}, true, 0)); // a closed box, faces inwards
    const scene::RayTracer t(s);
    constexpr double kSpacing = 1.0;
    EXPECT_EQ(bake::nearFieldOcclusion(t, upwardHit({5.0, 0.0, -5.0}), kSpacing, 1), 0.0) << "open floor";
    EXPECT_EQ(bake::nearFieldOcclusion(t, upwardHit({-9.75, 0.0, -9.75}), kSpacing, 1), 1.0) << "inside the box";
    constexpr int kHits = 400;
    constexpr double kHalfTolerance = 0.05;
    double mean = 0.0;
    for (int i = 0; i < kHits; ++i) mean += bake::nearFieldOcclusion(t, upwardHit({-5.0 + 0.025 * i, 0.0, -1e-3}), kSpacing, 1) / kHits;
    std::printf("[ measure  ] near-field occlusion at the foot of a wall: %.4f (closed form 0.5)\n", mean);
    EXPECT_NEAR(mean, 0.5, kHalfTolerance);
}

// Note [Unseen gather]: a hollow box on a floor under a uniform sky, its cavity (0.6 × 0.35 ×
// 0.6 m) far smaller than the gather's 1.5 m cells, so no probe is inside it. A hit on the
// cavity's floor must gather nothing from the probes outside: its gather point stays inside
// the cavity (lifted at most kGatherFreeFraction of the way to the lid, not the full quarter
// spacing that put it through the lid) and no corner sees it. A hit on the open floor keeps
// the full lift, its corners and the sky's light (a half of π·L at least: the box and the
// pole shade a little of its sky). Before the note the cavity's floor gathered the sky.
TEST(Bake, AClosedCavityGathersNothingFromProbesOutside) {
    scene::Scene s;
    s.materials.push_back(test::material("grey", glm::dvec3(0.5)));
    s.meshes.push_back(test::boxMesh({-3, -0.1, -3}, {3, 0, 3}, false, 0));
    s.meshes.push_back(test::boxMesh({-0.4, 0, -0.4}, {0.4, 0.5, 0.4}, false, 0));     // the shell, faces out
    s.meshes.push_back(test::boxMesh({-0.3, 0.05, -0.3}, {0.3, 0.4, 0.3}, true, 0));   // the cavity, faces in
    s.meshes.push_back(test::boxMesh({2.8, 0, 2.8}, {3, 3, 3}, false, 0));             // a pole: the domain 3 m high
    s.environment.type = scene::EnvironmentType::Constant;
    s.environment.radiance = glm::dvec3(1.0);
    const scene::RayTracer t(s);
    const lattice::ProbeField f = test::bakeField(t, test::bakeOptions(1.5, 8, 2));
    const scene::Hit inside = upwardHit({0.1, 0.05, 0.1}), open = upwardHit({-2.0, 0.0, 1.9});
    const bake::GatherCorners gi = bake::gatherCorners(t, f, inside), go = bake::gatherCorners(t, f, open);
    EXPECT_LE(gi.position.y, 0.05 + bake::kGatherFreeFraction * 0.35 + 1e-4) << "the lift stops short of the lid";
    EXPECT_EQ(gi.corners.count, 0) << "no probe outside sees into the cavity";
    EXPECT_EQ(bake::gatherIrradiance(t, f, inside), glm::dvec3(0.0));
    EXPECT_DOUBLE_EQ(go.position.y, bake::kGatherNormalBias * f.layout.spacing) << "nothing above the open floor: the full lift";
    EXPECT_GT(go.corners.count, 0);
    EXPECT_GT(bake::gatherIrradiance(t, f, open).x, 0.5 * kPi);
}

// The bake stops when its per-probe change and the change still to come are below the
// tolerance (remainingChange), not when the brightest probes stop changing: in two_rooms the
// default tolerance (0.01) must leave every probe's axis irradiance within kConverged of a
// bake run to 1e-5 (RMS over the valid probes, floored as the residual is). The interior of a
// room of albedo 0.7 falls by q ≈ 0.6–0.7 a pass, so a 1% tolerance on the remaining change
// leaves about 1%: kConverged = 0.02 is twice that. The global ratio the bake used before
// (Σ change² / Σ irradiance²) ran into the then 8-bounce cap there.
TEST(Bake, DefaultToleranceConvergesEveryRoom) {
    const test::TracedScene traced("two_rooms");
    bake::BakeOptions o;
    o.spacing = 0.675;
    o.cubeRes = 8; // a quarter of the default's rays: the convergence is the same (small for the sanitizer build)
    bake::BakeReport dflt, tight;
    const lattice::ProbeField a = bake::bake(traced.tracer, o, dflt);
    o.tolerance = 1e-5;
    o.bounces = 200;
    const lattice::ProbeField b = bake::bake(traced.tracer, o, tight);
    EXPECT_TRUE(dflt.converged);
    EXPECT_TRUE(tight.converged);
    EXPECT_LT(dflt.passes.size(), tight.passes.size());
    ASSERT_EQ(a.flags, b.flags);
    const std::size_t n = std::size_t(a.coefficientCount());
    std::vector<bake::ProbeChange> changes;
    std::vector<glm::dvec3> sa(n), sb(n);
    for (std::size_t i = 0; i < a.probeCapacity(); ++i) {
        if (!a.inLattice(i) || !(a.flags[i] & lattice::kProbeValid)) continue;
        for (std::size_t k = 0; k < n; ++k)
            for (int ch = 0; ch < 3; ++ch) {
                sa[k][ch] = double(a.shOf(i)[3 * k + std::size_t(ch)]);
                sb[k][ch] = double(b.shOf(i)[3 * k + std::size_t(ch)]);
            }
        changes.push_back(bake::probeChange(a.order, sb, sa)); // relative to the converged bake
    }
    ASSERT_FALSE(changes.empty());
    const double rms = bake::relativeChangeRms(changes);
    constexpr double kConverged = 0.02;
    std::printf("[ measure  ] two_rooms: %zu passes at the default tolerance, %zu at 1e-5; per-probe change still to come %.4f (RMS)\n",
                dflt.passes.size(), tight.passes.size(), rms);
    EXPECT_LT(rms, kConverged);
}

// Bit-identical output whatever the thread count.
TEST(Bake, DeterministicWhateverTheThreadCount) {
    const test::TracedScene traced("cornell_box");
    const scene::RayTracer& t = traced.tracer;
    bake::BakeOptions o = test::bakeOptions(0.12, 8, 2);
    o.supersample = 2;
    o.gradients = bake::GradientKind::Capture;
    std::vector<std::uint8_t> one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        bake::BakeReport r;
        one = lattice::serializeProbeFile(bake::bake(t, o, r));
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        bake::BakeReport r;
        two = lattice::serializeProbeFile(bake::bake(t, o, r));
    }
    EXPECT_EQ(one, two);
}

// Note [Gradient keep] (gradients.cpp): gradients stay only in the bricks where captures in
// their cells show them lowering the error, and in the file only if that pays over the field.
// On the Cornell box at 0.1 m (lattice gradients) the bake measures every brick, keeps some
// and drops some (measured: 5 of 8); a dropped brick's gradients are all zero and a kept
// one's are not; the error at the points as kept is at most the lower of "every brick" and
// "none" plus kCoupling (a brick's gradients also reach the cells below its lower faces,
// which its decision does not see, and a brick gaining less than 5% drops them: measured
// 14.0% against 13.9% with all and 15.9% with none; 0.5 points leaves room); with
// measuredGradients off nothing is measured and every probe keeps its gradient. In a closed
// furnace the radiance is uniform, so no brick's gradients help and the field has none.
TEST(Bake, GradientsStayOnlyWhereTheyHelp) {
    constexpr double kCoupling = 0.005;
    const test::TracedScene traced("cornell_box");
    bake::BakeOptions o = test::bakeOptions(0.1, 8, 2);
    o.gradients = bake::GradientKind::Lattice;
    bake::BakeReport r;
    const lattice::ProbeField f = bake::bake(traced.tracer, o, r);
    const bake::BakeReport::GradientKeep& k = r.gradientKeep;
    std::printf("[ measure  ] cornell_box 0.1 m: gradients kept in %zu of %zu bricks; error %.4f with all, %.4f with none, %.4f as kept\n",
                k.kept, k.bricks, k.errorWith, k.errorWithout, k.errorKept);
    ASSERT_TRUE(k.measured);
    EXPECT_GT(k.bricks, 0u);
    EXPECT_LE(k.bricks, f.bricks.size());
    EXPECT_GT(k.kept, 0u);
    EXPECT_LT(k.kept, k.bricks);
    EXPECT_LE(k.errorKept, std::min(k.errorWith, k.errorWithout) + kCoupling);
    ASSERT_TRUE(f.hasGradients);
    std::size_t nonZero = 0;
    const std::size_t perBrick = lattice::kProbesPerBrick * std::size_t(f.coefficientCount()) * 9;
    for (std::size_t b = 0; b < f.bricks.size(); ++b)
        nonZero += std::any_of(f.gradients.begin() + std::ptrdiff_t(b * perBrick), f.gradients.begin() + std::ptrdiff_t((b + 1) * perBrick),
                               [](float g) { return g != 0.0f; });
    EXPECT_EQ(nonZero, k.kept);

    o.measuredGradients = false;
    bake::BakeReport all;
    const lattice::ProbeField fa = bake::bake(traced.tracer, o, all);
    EXPECT_FALSE(all.gradientKeep.measured);
    EXPECT_TRUE(all.levels.empty());
    std::size_t zero = 0;
    for (std::size_t i = 0; i < fa.probeCapacity(); ++i)
        if (fa.inLattice(i) && (fa.flags[i] & lattice::kProbeValid))
            zero += std::all_of(fa.gradientOf(i), fa.gradientOf(i) + fa.coefficientCount() * 9, [](float g) { return g == 0.0f; });
    EXPECT_EQ(zero, 0u);

    const test::TracedScene furnace(test::furnace(0.5, 1.0));
    bake::BakeOptions fo = test::bakeOptions(0.5, 8, 2);
    fo.gradients = bake::GradientKind::Capture;
    bake::BakeReport fr;
    const lattice::ProbeField ff = bake::bake(furnace.tracer, fo, fr);
    EXPECT_TRUE(fr.gradientKeep.measured);
    EXPECT_EQ(fr.gradientKeep.kept, 0u);
    EXPECT_FALSE(ff.hasGradients);
    EXPECT_TRUE(ff.gradients.empty());
}

// The bounce passes' caches change the cost, not the result. The light cache gives the same
// bytes as shading every hit (with it, without it, and under a budget it does not fit); the
// hit replay (Note [Hit replay], capture_pass.cpp), the default when it fits, the same SH to
// the float rounding of its gather, and its later passes cast no rays.
TEST(Bake, HitReplayAgreesWithTheShadedCapture) {
    const test::TracedScene traced("cornell_box");
    bake::BakeOptions o = test::bakeOptions(0.12, 8, 3);
    o.supersample = 2;
    bake::BakeReport replayed, shaded, cached, tight;
    const lattice::ProbeField a = bake::bake(traced.tracer, o, replayed);
    EXPECT_GT(replayed.hitReplayBytes, 0u);
    EXPECT_EQ(replayed.lightCacheBytes, 0u);
    ASSERT_GE(replayed.passes.size(), 3u);
    EXPECT_GT(replayed.passes[1].rays, 0u) << "the first bounce pass records its hits";
    for (std::size_t p = 2; p < replayed.passes.size(); ++p) EXPECT_EQ(replayed.passes[p].rays, 0u) << "pass " << p << " replays";

    o.cacheBounceLights = false;
    const lattice::ProbeField b = bake::bake(traced.tracer, o, shaded);
    EXPECT_EQ(shaded.hitReplayBytes, 0u);
    EXPECT_EQ(shaded.lightCacheBytes, 0u);
    o.cacheBounceLights = true;
    // Room for the light cache beside the bake, not for the replay (which is larger).
    o.maxMemory = replayed.memoryEstimate + bake::lightCacheBytes(replayed.probes, replayed.options);
    ASSERT_LT(bake::lightCacheBytes(replayed.probes, replayed.options), replayed.hitReplayBytes);
    const lattice::ProbeField c = bake::bake(traced.tracer, o, cached);
    EXPECT_EQ(cached.hitReplayBytes, 0u);
    EXPECT_GT(cached.lightCacheBytes, 0u);
    o.maxMemory = replayed.memoryEstimate + bake::lightCacheBytes(replayed.probes, replayed.options) / 2; // the bake fits, no cache does
    const lattice::ProbeField d = bake::bake(traced.tracer, o, tight);
    EXPECT_EQ(tight.hitReplayBytes + tight.lightCacheBytes, 0u);
    EXPECT_EQ(lattice::serializeProbeFile(b), lattice::serializeProbeFile(c));
    EXPECT_EQ(lattice::serializeProbeFile(b), lattice::serializeProbeFile(d));

    // The replay sums the gather in float where the shading sums it in double: a coefficient
    // differs by a few float roundings of itself (6e-8 each), or of the mean coefficient where
    // it is near zero: measured 6.8e-6 at worst. kReplayAgreement = 5e-5, about 7× that, is
    // still far below any error the bake reports.
    constexpr double kReplayAgreement = 5e-5;
    ASSERT_EQ(a.sh.size(), b.sh.size());
    ASSERT_EQ(a.flags, b.flags);
    double scale = 0.0, worst = 0.0;
    for (std::size_t k = 0; k < b.sh.size(); ++k) scale += std::abs(double(b.sh[k])) / double(b.sh.size());
    for (std::size_t k = 0; k < b.sh.size(); ++k)
        worst = std::max(worst, std::abs(double(a.sh[k]) - double(b.sh[k])) / std::max(std::abs(double(b.sh[k])), scale));
    std::printf("[ measure  ] hit replay against shading: worst coefficient difference %.3g (relative)\n", worst);
    EXPECT_LE(worst, kReplayAgreement);
    EXPECT_GT(worst, 0.0) << "the replay is a different sum (if this fails, the replay was not used)";
}

// Probes inside a solid box see back faces: those near its surface move out (relocated),
// the deep ones are invalid and filled from their valid neighbours; none stays "valid"
// at its original position inside.
TEST(Bake, ProbesInsideASolidAreDetected) {
    scene::Scene s;
    s.materials.push_back(test::material("grey", glm::dvec3(0.5)));
    s.meshes.push_back(test::boxMesh(glm::dvec3(-0.45), glm::dvec3(0.45), false, 0));   // the solid
    s.probeVolumes.push_back({glm::dvec3(-1.0), glm::dvec3(1.0)});
    s.environment.type = scene::EnvironmentType::Constant;
    s.environment.radiance = glm::dvec3(1.0);
    const scene::RayTracer t(s);
    bake::BakeOptions o;
    o.spacing = 0.2; // probes at ±0.1, ±0.3, … : the 64 with |x|,|y|,|z| ≤ 0.3 are inside
    o.cubeRes = 8;
    o.bounces = 1;
    o.errorPoints = 0;
    bake::BakeReport r;
    const lattice::ProbeField f = bake::bake(t, o, r);
    std::size_t inside = 0, insideValidUnmoved = 0;
    for (std::size_t i = 0; i < f.probeCapacity(); ++i) {
        if (!f.inLattice(i)) continue;
        const glm::dvec3 p = f.layout.position(f.probeCoord(i));
        if (std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}) < 0.45) {
            ++inside;
            if ((f.flags[i] & lattice::kProbeValid) && !(f.flags[i] & lattice::kProbeRelocated)) ++insideValidUnmoved;
        }
    }
    EXPECT_EQ(inside, 64u);
    EXPECT_EQ(insideValidUnmoved, 0u);
    EXPECT_GT(r.invalidProbes, 0u);
    EXPECT_EQ(r.filledProbes, r.invalidProbes);
    std::printf("[ measure  ] solid box: %zu probes inside, %zu relocated, %zu invalid and filled\n", inside, r.relocatedProbes, r.invalidProbes);
}

// The Cornell box: interpolated probe irradiance at 50 fixed points against the reference
// path tracer (all bounces), relative to the reference, floored at 10% of the points' mean
// irradiance (facing away from the light E is near zero, where a ratio means nothing).
// Bound. Order 3 truncates the clamped cosine: for light from one small source its worst
// error is 3/32 ≈ 9.4% of the irradiance facing the source, spread over every normal
// (convolution_test: the L2 series is 3/32 + t/2 + 15t²/32 against max(0, t)), and the box's
// light is small, bright and close; trilinear interpolation between probes 7 cm apart adds
// the error of a linear fit to a field that varies on the scale of the light's distance
// (points reach to 5 cm from the walls, beyond the outermost probes). Measured: 19.5% mean,
// 60% p95; order 5 alone brings the mean to 15%, half the spacing alone to 16% (printed
// below), so both sources weigh about equally. Bounds: mean 25%, p95 75%.
TEST(Bake, CornellBoxAgainstReference) {
    const test::TracedScene traced("cornell_box");
    const scene::RayTracer& t = traced.tracer;
    bake::BakeOptions o = test::bakeOptions(0.07, 16, 6);
    bake::BakeReport r;
    const lattice::ProbeField f = bake::bake(t, o, r);
    reference::ReferenceOptions ro;
    ro.samples = 4096;
    std::vector<glm::dvec3> refs, fields, points, normals;
    SplitMix64 rng(99);
    cubemap::CaptureOptions inside;
    inside.resolution = 4;
    while (refs.size() < 50) {
        // Free space inside the box (not inside the blocks, whose interiors are black).
        const glm::dvec3 p(0.06 + 0.44 * rng.uniform(), 0.05 + 0.45 * rng.uniform(), 0.06 + 0.44 * rng.uniform());
        if (cubemap::renderCubeMap(t, p, inside).backFaceFraction() > 0.0) continue;
        const double z = 1.0 - 2.0 * rng.uniform(), phi = 2 * kPi * rng.uniform();
        const glm::dvec3 n(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z);
        points.push_back(p);
        normals.push_back(n);
        refs.push_back(reference::irradiance(t, p, n, ro).mean);
        fields.push_back(bake::sampleIrradiance(f, p, n, {}));
    }
    double meanE = 0.0;
    for (const auto& e : refs) meanE += (e.x + e.y + e.z) / 3.0 / double(refs.size());
    std::vector<double> rel;
    for (std::size_t k = 0; k < refs.size(); ++k)
        rel.push_back(glm::length(fields[k] - refs[k]) / std::sqrt(3.0) / std::max((refs[k].x + refs[k].y + refs[k].z) / 3.0, 0.1 * meanE));
    std::sort(rel.begin(), rel.end());
    double mean = 0.0;
    for (double v : rel) mean += v / double(rel.size());
    std::printf("[ measure  ] Cornell box, %zu probes, %zu passes: irradiance mean rel. error %.2f%%, p95 %.2f%%\n", r.probes,
                r.passes.size(), 100 * mean, 100 * rel[47]);
    EXPECT_LE(mean, 0.25);
    EXPECT_LE(rel[47], 0.75);
}

// Thin walls with the defaults (`nimbus bake two_rooms.json -o OUT`, the runtime's default
// leak-aware sampling): on the dark side 5 and 10 cm from the 10 cm wall, facing it, away from
// it and up, away from the doorway, every point within 2× the reference (the bar; with
// 2×2 distance bins a face the worst was 8.2×), and leak-aware sampling closer than trilinear
// on these points together (mean |log ratio|; docs/bake.md "Leak statistics") and at each one
// no farther than the reference can resolve: by at most kResolvable of its relative standard
// errors (4,096 paths: about 6% on this dark side). Measured: at most 0.56 of them farther
// (0.032 in log, at a point both samplers read 5% low).
TEST(Bake, DarkSideOfAThinWallIsWithinTwiceTheReference) {
    const test::TracedScene traced("two_rooms");
    const scene::RayTracer& t = traced.tracer;
    bake::BakeOptions o;
    o.errorPoints = 0;
    const lattice::ProbeField f = test::bakeField(t, o);
    reference::ReferenceOptions ro;
    ro.samples = 4096;
    constexpr double kResolvable = 3.0;
    double worst = 1.0, logLeak = 0.0, logPlain = 0.0, worstExcess = -1.0;
    int count = 0;
    for (double x : {4.15, 4.2})
        for (double y : {0.5, 1.5, 2.5})
            for (double z : {0.4, 1.0, 3.0, 3.6})
                for (const glm::dvec3 n : {glm::dvec3(-1, 0, 0), glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0)}) {
                    const glm::dvec3 p(x, y, z);
                    const reference::IrradianceEstimate est = reference::irradiance(t, p, n, ro);
                    const double ref = est.mean.x;
                    const double leak = std::max(bake::sampleIrradiance(f, p, n, {false, true}).x / ref, 1e-9);
                    const double plain = std::max(bake::sampleIrradiance(f, p, n, {false, false}).x / ref, 1e-9);
                    EXPECT_GT(leak, 0.5) << p.x << ", " << p.y << ", " << p.z << " facing " << n.x << ", " << n.y << ", " << n.z;
                    EXPECT_LT(leak, 2.0) << p.x << ", " << p.y << ", " << p.z << " facing " << n.x << ", " << n.y << ", " << n.z;
                    worst = std::max({worst, leak, 1.0 / leak});
                    const double excess = (std::abs(std::log(leak)) - std::abs(std::log(plain))) / (est.standardError.x / ref);
                    EXPECT_LE(excess, kResolvable) << p.x << ", " << p.y << ", " << p.z << " facing " << n.x << ", " << n.y << ", " << n.z;
                    worstExcess = std::max(worstExcess, excess);
                    logLeak += std::abs(std::log(leak));
                    logPlain += std::abs(std::log(plain));
                    ++count;
                }
    std::printf("[ measure  ] dark side 5-10 cm from the wall, %d points: leak-aware worst %.2fx, mean |log ratio| %.3f; trilinear %.3f; "
                "leak-aware at most %.2f reference standard errors farther\n",
                count, worst, logLeak / count, logPlain / count, worstExcess);
    EXPECT_LT(logLeak, logPlain);
}

// The light-leak scene: only the west room is lit. In the dark east room the reference
// irradiance is small (light arrives only through the doorway). The probes in the 10 cm wall
// are relocated through its nearest face (bake/relocate.h), so neither sampler interpolates
// across the wall from the lit side: both read the dark side within kLeakBound of the
// reference (the bound for the dark side of two_rooms). Before that relocation the
// in-wall probes were filled from the lit side and trilinear read 3.4× the reference (0.378
// against 0.112), which this bound fails.
TEST(Bake, NeitherSamplerLeaksLightThroughAWall) {
    constexpr double kLeakBound = 2.0;
    const test::TracedScene traced("two_rooms");
    const scene::RayTracer& t = traced.tracer;
    bake::BakeOptions o = test::bakeOptions(0.5, 16, 4);
    const lattice::ProbeField f = test::bakeField(t, o);
    reference::ReferenceOptions ro;
    ro.samples = 4096;
    double refSum = 0.0, plainSum = 0.0, leakSum = 0.0;
    int count = 0;
    for (double x : {4.2, 4.4, 4.7}) // close to the wall, on the dark side
        for (double y : {0.5, 1.5, 2.5})
            for (double z : {0.4, 3.6}) { // away from the doorway (z in [1.5, 2.5])
                const glm::dvec3 p(x, y, z), n(-1, 0, 0); // facing the wall
                refSum += reference::irradiance(t, p, n, ro).mean.x;
                plainSum += bake::sampleIrradiance(f, p, n, {false, false}).x;
                leakSum += bake::sampleIrradiance(f, p, n, {false, true}).x;
                ++count;
            }
    const double ref = refSum / count, plain = plainSum / count, leak = leakSum / count;
    std::printf("[ measure  ] dark room next to the wall: reference E %.3f, trilinear %.3f, leak-aware %.3f\n", ref, plain, leak);
    EXPECT_LT(plain, kLeakBound * ref) << "trilinear interpolation leaks light through the wall";
    EXPECT_GT(plain, ref / kLeakBound) << "trilinear interpolation darkens the wall's dark side";
    EXPECT_LT(leak, kLeakBound * ref) << "leak-aware sampling leaks light through the wall";
    EXPECT_GT(leak, ref / kLeakBound) << "leak-aware sampling darkens the wall's dark side";
}

// --sparse allocates only the bricks near geometry: two small boxes 10 m apart leave the
// space between them unallocated, and the report says how much that saved.
TEST(Bake, SparseSkipsEmptySpace) {
    scene::Scene s;
    s.materials.push_back(test::material("grey", glm::dvec3(0.5)));
    s.meshes.push_back(test::boxMesh(glm::dvec3(0.0), glm::dvec3(0.5), false, 0));
    s.meshes.push_back(test::boxMesh(glm::dvec3(9.5, 2.5, 2.5), glm::dvec3(10.0, 3.0, 3.0), false, 0));
    s.environment.type = scene::EnvironmentType::Constant;
    s.environment.radiance = glm::dvec3(1.0);
    const scene::RayTracer t(s);
    bake::BakeOptions o = test::bakeOptions(0.25, 8, 1);
    bake::BakeReport dense, sparse;
    const lattice::ProbeField fd = bake::bake(t, o, dense);
    o.sparse = true;
    const lattice::ProbeField fs = bake::bake(t, o, sparse);
    std::printf("[ measure  ] sparse: %zu of %zu probes baked, %zu skipped, %.1f KiB saved\n", sparse.probes, sparse.latticeProbes,
                sparse.skippedProbes, double(sparse.memorySaved) / 1024.0);
    EXPECT_EQ(dense.skippedProbes, 0u);
    EXPECT_GT(sparse.skippedProbes, dense.probes / 3);
    EXPECT_GT(sparse.memorySaved, 0u);
    EXPECT_LT(fs.bytes(), fd.bytes());
    // Probes next to the boxes are kept; the middle of the gap is not allocated.
    EXPECT_GE(fs.probeIndex(glm::ivec3(3, 3, 3)), 0);                          // 0.4 m from the first box
    EXPECT_LT(fs.probeIndex(glm::ivec3(fs.layout.dims.x / 2, 6, 6)), 0);       // 4 m from both
    // Where both have the probe, the values agree.
    const std::int64_t a = fd.probeIndex({3, 3, 3}), b = fs.probeIndex({3, 3, 3});
    ASSERT_GE(b, 0);
    EXPECT_EQ(fd.shOf(std::size_t(a))[0], fs.shOf(std::size_t(b))[0]);
}

// Lights where the bake's formulas divide by zero or see nothing: a point light exactly at a
// probe, one inside a solid, a sun below the horizon, the sun alone, a sphere light around a
// probe, a rect light whose plane passes through probes (their solid angle is zero) and a tiny
// one a millimetre from a probe. Every probe value stays finite (the probe file's own loader
// accepts the bake) and so does sampling at the light.
TEST(Bake, ExtremeLightPlacementsStayFinite) {
    auto point = [](glm::dvec3 at) {
        scene::Light l;
        l.type = scene::LightType::Point;
        l.position = at;
        l.intensity = glm::dvec3(5.0);
        return l;
    };
    auto sun = [](glm::dvec3 travelling) {
        scene::Light l;
        l.type = scene::LightType::Directional;
        l.direction = glm::normalize(travelling);
        l.irradiance = glm::dvec3(3.0);
        l.angularRadius = 0.01;
        return l;
    };
    auto sphere = [](glm::dvec3 at, double radius) {
        scene::Light l;
        l.type = scene::LightType::Sphere;
        l.center = at;
        l.radius = radius;
        l.radiance = glm::dvec3(4.0);
        return l;
    };
    auto rect = [](glm::dvec3 corner, double size) {
        scene::Light l;
        l.type = scene::LightType::Rect;
        l.corner = corner;
        l.edgeU = {size, 0.0, 0.0};
        l.edgeV = {0.0, 0.0, size};
        l.radiance = glm::dvec3(4.0);
        l.twoSided = true;
        return l;
    };
    struct Case {
        const char* name;
        scene::Light light;
        bool solid;
    };
    const Case cases[] = {
        {"point light at a probe", point({0.25, 0.25, 0.25}), false},
        {"point light inside a solid", point({0.0, -0.5, 0.0}), true},
        {"sun below the horizon", sun({0.2, 1.0, 0.1}), false},
        {"sun from above", sun({0.2, -1.0, 0.1}), false},
        {"sphere light around a probe", sphere({0.25, 0.25, 0.25}, 0.1), false},
        {"rect light in the plane of probes", rect({-0.9, 0.25, -0.9}, 1.8), false},
        {"tiny rect light a millimetre from a probe", rect({0.2499, 0.251, 0.2499}, 2e-4), false},
    };
    for (const Case& c : cases) {
        // Point lights in a closed grey box [−1, 1]³ (probes at ±0.25, ±0.75); suns over a slab.
        scene::Scene s = test::furnace(0.5, 0.0);
        if (c.solid) s.meshes.push_back(test::boxMesh(glm::dvec3(-0.2, -0.7, -0.2), glm::dvec3(0.2, -0.3, 0.2), false, 0));
        if (c.light.type == scene::LightType::Directional) {
            s.meshes = {test::boxMesh(glm::dvec3(-1, -0.1, -1), glm::dvec3(1, 0, 1), false, 0)};
            s.probeVolumes.push_back({glm::dvec3(-1, 0, -1), glm::dvec3(1, 2, 1)});
        }
        s.lights.push_back(c.light);
        const test::TracedScene traced(std::move(s));
        bake::BakeOptions o = test::bakeOptions(0.5, 8, 2);
        o.gradients = bake::GradientKind::Capture;
        const lattice::ProbeField f = test::bakeField(traced.tracer, o);
        EXPECT_NO_THROW((void)lattice::parseProbeFile(lattice::serializeProbeFile(f), c.name)) << c.name;
        for (const glm::dvec3 at : {glm::dvec3(0.25), glm::dvec3(0.0, -0.5, 0.0), glm::dvec3(0.1, 0.5, -0.3)})
            for (const bool leak : {false, true}) {
                const glm::dvec3 e = bake::sampleIrradiance(f, at, {0, 1, 0}, {true, leak});
                EXPECT_TRUE(std::isfinite(e.x) && std::isfinite(e.y) && std::isfinite(e.z)) << c.name;
            }
    }
}

// On several ranks the memory estimate counts pass 0's exchange at its peak: every probe's
// record held twice (the gathered buffer and each rank's copy). At order 3 capture_pass.cpp
// packs flags (1), offset (12), 54 distance bins × (mean, mean square) in float (432), the
// delta and current SH as 9 dvec3 each (432), the rays (8) and the sky layer (108): 993 bytes.
TEST(Bake, MemoryEstimateCountsTheExchangeOnSeveralRanks) {
    struct TwoRanks final : bake::Distribution {
        int rank() const override { return 0; }
        int size() const override { return 2; }
        std::vector<std::vector<std::uint8_t>> allGather(const std::vector<std::uint8_t>&) override { return {}; }
    } two;
    bake::BakeOptions o;
    o.order = 3;
    o.cubeRes = 16;
    o.supersample = 1;
    const std::uint64_t alone = bake::estimateMemory(1000, o, 500, 2);
    o.distribution = &two;
    EXPECT_EQ(bake::estimateMemory(1000, o, 500, 2) - alone, 2u * 1000u * 993u);
}
