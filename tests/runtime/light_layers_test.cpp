// Light layers (nimbus/lattice/runtime_light.h): lights marked "bake": "runtime" are stored as
// per-probe visibility and evaluated exactly by every sampler. Closed forms first (a scene
// that does not reflect: the samplers must give the light's exact direct irradiance where
// every probe around sees it, and zero where none does), then the layers against the
// reference's matching components in a scene that bounces, and the runtime library against
// the bake's sampler.
#include "bake_fixture.h"
#include "scene_builders.h"

#include <nimbus/bake/bake.h>
#include <nimbus/bake/representation.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/reference/path_tracer.h>
#include <nimbus/runtime/probe_volume.h>
#include <nimbus/sh/basis.h>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <span>

using namespace nimbus;

namespace {

bake::BakeOptions layerOptions(int bounces, double spacing = 0.25) {
    bake::BakeOptions o = test::bakeOptions(spacing, 8, bounces);
    o.gradients = bake::GradientKind::None;
    return o;
}

// The scene's own direct irradiance from every delta light at p (double precision, the
// scene's formulas: scene::Light::spotFalloff), unshadowed.
glm::dvec3 exactDirect(const scene::Scene& s, const glm::dvec3& p, const glm::dvec3& n) {
    glm::dvec3 e(0.0);
    for (const scene::Light& l : s.lights) {
        if (l.type == scene::LightType::Directional) {
            e += l.irradiance * std::max(0.0, glm::dot(n, -l.direction));
            continue;
        }
        const glm::dvec3 d = l.position - p;
        const double r2 = glm::dot(d, d);
        const glm::dvec3 w = d / std::sqrt(r2);
        double f = std::max(0.0, glm::dot(n, w)) / r2;
        if (l.type == scene::LightType::Spot) f *= l.spotFalloff(-w);
        e += l.intensity * f;
    }
    return e;
}

glm::dvec3 randomNormal(SplitMix64& rng) {
    const double z = 1.0 - 2.0 * rng.uniform(), phi = 2.0 * kPi * rng.uniform();
    return {std::sqrt(1.0 - z * z) * std::cos(phi), std::sqrt(1.0 - z * z) * std::sin(phi), z};
}

double relative(const glm::dvec3& a, const glm::dvec3& b, double floor) {
    return glm::length(a - b) / std::max(glm::length(b), floor);
}

} // namespace

// Where all eight probes around a point see every light (above the table; the spot's cone is
// evaluated at the point, so its edge needs no probes), the samplers
// give the exact direct irradiance: the float formulas against the scene's double ones, to
// kFloatTolerance. Where none of them sees the lamp
// (under the table's middle), the lamp contributes exactly nothing.
// The same lights baked into the SH instead are far off near the lamp (printed): that is the
// error the layer removes.
TEST(LightLayers, RuntimeLightsAreExactWhereTheProbesSeeThem) {
    // The samplers evaluate the lights in float: the position's and the cosines' rounding is
    // about 1e-6 relative, amplified up to ~20× where the spot's smoothstep is near zero at
    // its cone's edge. Any modelling error (a wrong falloff, a missing cosine, the SH) is
    // orders of magnitude larger.
    constexpr double kFloatTolerance = 3e-5;
    const test::TracedScene traced(test::tableScene(0.0, true));
    const test::TracedScene baked(test::tableScene(0.0, false));
    const lattice::ProbeField f = test::bakeField(traced.tracer, layerOptions(0));
    const lattice::ProbeField g = test::bakeField(baked.tracer, layerOptions(0));
    ASSERT_EQ(f.runtimeLights.size(), 3u);
    EXPECT_EQ(f.runtimeLights[0].name, "lamp");
    EXPECT_TRUE(g.runtimeLights.empty());
    for (float v : f.sh) ASSERT_EQ(v, 0.0f); // black surfaces, no sky: nothing is baked
    const runtime::ProbeVolume volume{lattice::ProbeField(f)};
    SplitMix64 rng(7);
    double worstRuntime = 0.0, meanBaked = 0.0;
    int open = 0;
    while (open < 200) {
        // Above the table top, below the lamp by at least 0.2 m, inside the probe volume.
        const glm::dvec3 p(0.3 + 3.4 * rng.uniform(), 1.45 + 0.9 * rng.uniform(), 0.3 + 3.4 * rng.uniform());
        if (glm::length(p - glm::dvec3(2.0, 2.6, 2.0)) < 0.2) continue;
        const glm::dvec3 n = randomNormal(rng);
        const glm::dvec3 want = exactDirect(traced.scene, p, n);
        const glm::dvec3 bakeSampler = bake::sampleIrradiance(f, p, n, {});
        const glm::dvec3 runtimeBatch(volume.irradiance(glm::vec3(p), glm::vec3(n)));
        const double floor = 1e-3 * glm::length(exactDirect(traced.scene, p, glm::normalize(glm::dvec3(0.5, 1.0, 0.3))));
        worstRuntime = std::max({worstRuntime, relative(bakeSampler, want, floor), relative(runtimeBatch, want, floor)});
        meanBaked += relative(bake::sampleIrradiance(g, p, n, {}), want, 0.1 * glm::length(want) + floor) / 200.0;
        ++open;
    }
    std::printf("[ measure  ] lamp, spot and sun above a table, 0.25 m probes: runtime layer worst rel. error %.2e; "
                "the same lights baked into L2 SH: mean %.1f%%\n",
                worstRuntime, 100.0 * meanBaked);
    EXPECT_LE(worstRuntime, kFloatTolerance);
    EXPECT_GT(meanBaked, 100.0 * kFloatTolerance); // the test can tell the layer from the SH

    // Under the middle of the table: the lamp and the sun are hidden from every probe around.
    for (const glm::dvec3 p : {glm::dvec3(2.0, 0.5, 2.0), glm::dvec3(1.8, 0.3, 2.2), glm::dvec3(2.2, 0.7, 1.9)}) {
        const std::vector<double> vb = bake::sampleVisibility(f, p, {0, 1, 0}, {});
        float vr[3];
        volume.lightVisibility(glm::vec3(p), {0, 1, 0}, {}, vr);
        EXPECT_EQ(vb[0], 0.0);
        EXPECT_EQ(vr[0], 0.0f);
        // What is left is the spot's and the sun's direct light times their visibility.
        glm::dvec3 others(0.0);
        for (std::size_t l = 1; l < 3; ++l)
            others += vb[l] * glm::dvec3(lattice::directIrradiance(f.runtimeLights[l], glm::vec3(p), {0, 1, 0}));
        const glm::dvec3 e = bake::sampleIrradiance(f, p, {0, 1, 0}, {});
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(e[c], others[c], 1e-6 * (others[c] + 1.0));
    }
}

// The target search's representations (nimbus/bake/representation.h). Folded into the SH,
// the table scene's three runtime lights are what a bake of the same lights not marked
// runtime stores: with black surfaces and no bounce the probes' SH is the lights' alone,
// E·v·Y(ω) at each probe. The fold evaluates each light in float (lattice::incidentLight),
// the bake in double: about 1e-6 relative, amplified near the spot's smoothstep edge as in
// the test above; measured 3.6e-5 of a probe's largest coefficient at worst. kFoldTolerance
// = 1e-4 keeps a margin of 3; a light left out, a wrong visibility or direction would be
// 1e-2 or more.
// Truncated to order 2, every level's coefficients are the first four of the field's, and
// an order out of range is refused.
TEST(LightLayers, FoldedRuntimeLightsAreTheBakedOnes) {
    constexpr double kFoldTolerance = 1e-4;
    const test::TracedScene traced(test::tableScene(0.0, true));
    const test::TracedScene baked(test::tableScene(0.0, false));
    const lattice::ProbeField f = test::bakeField(traced.tracer, layerOptions(0));
    const lattice::ProbeField g = test::bakeField(baked.tracer, layerOptions(0));
    const lattice::ProbeField folded = bake::lightsInSH(traced.tracer, f, 7);
    EXPECT_TRUE(folded.runtimeLights.empty());
    EXPECT_TRUE(folded.visibility.empty());
    EXPECT_FALSE(folded.hasEdgeDistances);
    ASSERT_EQ(folded.sh.size(), g.sh.size());
    const std::size_t n = std::size_t(g.coefficientCount()) * 3;
    double worst = 0.0;
    int probes = 0;
    for (std::size_t i = 0; i < g.probeCapacity(); ++i) {
        if (!g.inLattice(i) || !(g.flags[i] & lattice::kProbeValid)) continue;
        double scale = 0.0;
        for (std::size_t k = 0; k < n; ++k) scale = std::max(scale, std::abs(double(g.shOf(i)[k])));
        for (std::size_t k = 0; k < n; ++k)
            worst = std::max(worst, std::abs(double(folded.shOf(i)[k]) - double(g.shOf(i)[k])) / std::max(scale, 1e-6));
        ++probes;
    }
    std::printf("[ measure  ] runtime lights folded into the SH against the same lights baked, %d probes: worst %.2e of a probe's largest coefficient\n",
                probes, worst);
    EXPECT_GT(probes, 100);
    EXPECT_LE(worst, kFoldTolerance);
    const lattice::ProbeField roundTrip = lattice::parseProbeFile(lattice::serializeProbeFile(folded), "folded");
    EXPECT_EQ(roundTrip.sh, folded.sh);

    const lattice::ProbeField l1 = bake::truncatedOrder(f, 2);
    ASSERT_EQ(l1.order, 2);
    ASSERT_EQ(l1.sh.size(), f.sh.size() / 9 * 4);
    for (std::size_t i = 0; i < f.probeCapacity(); ++i)
        for (std::size_t k = 0; k < 12; ++k) ASSERT_EQ(l1.shOf(i)[k], f.shOf(i)[k]) << "probe " << i;
    EXPECT_EQ(l1.visibility, f.visibility) << "the layers stay";
    EXPECT_THROW((void)bake::truncatedOrder(f, 0), InvalidArgument);
    EXPECT_THROW((void)bake::truncatedOrder(f, 4), InvalidArgument);
}

// A scene that bounces (albedo 0.6): each layer against the reference's matching component.
//   Total: the reference irradiance (all of it).
//   Baked: the reference minus the lights' direct irradiance at the point (exact, shadowed
//          by a ray from the point): what the SH holds is then the bounce alone.
// Tolerances: the bounce is smooth at 0.25 m, but its SH at L2 and the capture's 8² faces
// leave about 10% on average (measured 5–8%); 15% mean is the bound, with the reference's
// noise (1024 paths, under 2%) inside it. The layered Total must also be no worse than the
// same lights baked into the SH (plus the reference noise).
TEST(LightLayers, EachLayerMatchesTheReferencesComponent) {
    const test::TracedScene traced(test::tableScene(0.6, true));
    const test::TracedScene baked(test::tableScene(0.6, false));
    const lattice::ProbeField f = test::bakeField(traced.tracer, layerOptions(6));
    const lattice::ProbeField g = test::bakeField(baked.tracer, layerOptions(6));
    reference::ReferenceOptions ro;
    ro.samples = 1024;
    SplitMix64 rng(11);
    struct Sample {
        glm::dvec3 p, n, total, direct;
    };
    std::vector<Sample> pts;
    double meanTotal = 0.0;
    while (pts.size() < 40) {
        const glm::dvec3 p(0.3 + 3.4 * rng.uniform(), 0.1 + 2.3 * rng.uniform(), 0.3 + 3.4 * rng.uniform());
        const bool inTable = p.x > 1.15 && p.x < 2.85 && p.z > 1.15 && p.z < 2.85 && p.y > 0.95 && p.y < 1.25;
        if (inTable || glm::length(p - glm::dvec3(2.0, 2.6, 2.0)) < 0.3) continue;
        Sample s{p, randomNormal(rng), {}, {}};
        s.total = reference::irradiance(traced.tracer, p, s.n, ro).mean;
        for (const scene::Light& l : traced.scene.lights) { // shadowed direct, exact
            const glm::dvec3 to = l.type == scene::LightType::Directional ? -l.direction : glm::normalize(l.position - p);
            const float far = l.type == scene::LightType::Directional ? 1e30f : float(glm::length(l.position - p) - 1e-3);
            if (traced.tracer.occluded(scene::Ray{glm::vec3(p), glm::vec3(to), 1e-4f, far})) continue;
            scene::Scene one;
            one.lights = {l};
            s.direct += exactDirect(one, p, s.n);
        }
        meanTotal += glm::length(s.total) / 40.0;
        pts.push_back(s);
    }
    double errTotal = 0.0, errBaked = 0.0, errAllBaked = 0.0, bounce = 0.0;
    for (const Sample& s : pts) {
        const double floor = 0.1 * meanTotal;
        errTotal += relative(bake::sampleIrradiance(f, s.p, s.n, {}), s.total, floor) / 40.0;
        errAllBaked += relative(bake::sampleIrradiance(g, s.p, s.n, {}), s.total, floor) / 40.0;
        bake::SampleOptions only;
        only.layer = bake::Layer::Baked;
        errBaked += relative(bake::sampleIrradiance(f, s.p, s.n, only), s.total - s.direct, floor) / 40.0;
        bounce += glm::length(s.total - s.direct) / glm::length(s.total) / 40.0;
    }
    std::printf("[ measure  ] table scene, albedo 0.6: Total %.1f%%, Baked layer vs reference minus direct %.1f%% "
                "(bounce %.0f%% of the light); the lights baked into the SH %.1f%%\n",
                100 * errTotal, 100 * errBaked, 100 * bounce, 100 * errAllBaked);
    EXPECT_LE(errTotal, 0.15);
    EXPECT_LE(errBaked, 0.15);
    EXPECT_LE(errTotal, errAllBaked + 0.02);
}

// The runtime library and the bake's sampler are one definition: on the bouncing scene, at
// points everywhere (inside the table's shadow and out, with gradients, leak-aware or not,
// each layer), the batch kernel, the scalar path and the bake's double sampler agree to
// float rounding (2e-4 relative: the SH sums in float, floored at 1% of the typical
// irradiance). lightVisibility equals the bake's visibility to 1e-5: a fraction in [0, 1]
// mixed by leak weights the runtime computes in float (a cubed Chebyshev ratio, normalised
// over eight corners) — tens of float ulps; measured 1.3e-6 at worst.
TEST(LightLayers, RuntimeAgreesWithTheBakesSampler) {
    const test::TracedScene traced(test::tableScene(0.6, true));
    bake::BakeOptions o = layerOptions(2);
    o.gradients = bake::GradientKind::Lattice;
    o.measuredGradients = false; // on every probe: the samplers' agreement is the subject
    const lattice::ProbeField f = test::bakeField(traced.tracer, o);
    const runtime::ProbeVolume volume{lattice::ProbeField(f)};
    SplitMix64 rng(3);
    for (const bool leak : {false, true})
        for (const lattice::Layer layer : {lattice::Layer::Total, lattice::Layer::Baked}) {
            runtime::SampleOptions ro;
            ro.leakAware = leak;
            ro.layer = layer;
            bake::SampleOptions bo{true, leak, layer};
            std::vector<float> px, py, pz, nx, ny, nz;
            std::vector<glm::dvec3> want;
            for (int i = 0; i < 100; ++i) {
                const glm::dvec3 p(-0.2 + 4.4 * rng.uniform(), 0.05 + 3.0 * rng.uniform(), -0.2 + 4.4 * rng.uniform());
                const glm::dvec3 n = randomNormal(rng);
                px.push_back(float(p.x)), py.push_back(float(p.y)), pz.push_back(float(p.z));
                nx.push_back(float(n.x)), ny.push_back(float(n.y)), nz.push_back(float(n.z));
                want.push_back(bake::sampleIrradiance(f, glm::dvec3(glm::vec3(p)), glm::dvec3(glm::vec3(n)), bo));
                const std::vector<double> vb = bake::sampleVisibility(f, glm::dvec3(glm::vec3(p)), glm::dvec3(glm::vec3(n)), bo);
                float vr[3];
                volume.lightVisibility(glm::vec3(p), glm::vec3(n), ro, vr);
                for (int l = 0; l < 3; ++l) EXPECT_NEAR(vr[l], vb[std::size_t(l)], 1e-5);
            }
            std::vector<float> r(100), g(100), b(100);
            volume.irradianceBatch(px, py, pz, nx, ny, nz, r, g, b, ro);
            for (std::size_t i = 0; i < 100; ++i) {
                const glm::vec3 p(px[i], py[i], pz[i]), n(nx[i], ny[i], nz[i]);
                const glm::dvec3 scalar(volume.irradianceScalar(p, n, ro));
                const double floor = 0.01 * glm::length(want[0]) + 1e-3;
                EXPECT_LE(relative(glm::dvec3(r[i], g[i], b[i]), want[i], floor), 2e-4) << i << (leak ? " leak-aware" : "");
                EXPECT_LE(relative(scalar, want[i], floor), 2e-4) << i;
            }
        }
    // radianceSH: Total − Baked is the lights' deltas, (E·v) Y_k(ω).
    const glm::vec3 p(2.0f, 1.9f, 2.0f);
    std::vector<glm::vec3> total(9), only(9);
    runtime::SampleOptions ro;
    ro.gradients = false;
    volume.radianceSH(p, {0, 1, 0}, ro, total);
    ro.layer = lattice::Layer::Baked;
    volume.radianceSH(p, {0, 1, 0}, ro, only);
    float vis[3];
    volume.lightVisibility(p, {0, 1, 0}, ro, vis);
    glm::vec3 dc(0.0f);
    for (std::size_t l = 0; l < 3; ++l) dc += vis[l] * lattice::incidentLight(f.runtimeLights[l], p).irradiance * float(0.5 / std::sqrt(kPi));
    for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(total[0][ch] - only[0][ch], dc[ch], 1e-4f * dc[ch]);
}

// Bit-identical bytes at 1 and 2 threads with light layers, and the file round-trips them.
// Note [Shadow edges] on a straight edge: a roof over x < 0 under a sun straight overhead
// shadows x < 0 and lights x > 0 (the edge the plane x = 0). Each probe's edge distance is its
// x (clamped to ± a spacing) up to the search's error: the nearest of its 16 directions is
// 11.25° off +x (÷ cos 11.25°: 2%) and the bisection's 1/512 spacing. So the sampled
// visibility is exact (0 or 1) from one ramp's half-width (plus that error) of the edge on,
// where the blended fractions the file held before version 7 are wrong across the whole cell;
// the bake's sampler, the runtime's scalar path and its batch kernel give the same values.
TEST(LightLayers, ShadowEdgeDistancesPutTheEdgeWhereItIs) {
    scene::Scene s;
    s.materials.push_back(test::material("black", glm::dvec3(0.0)));
    s.meshes.push_back(test::boxMesh({-3.0, 2.0, -3.0}, {0.0, 2.1, 3.0}, false, 0));
    scene::Light sun;
    sun.type = scene::LightType::Directional;
    sun.name = "sun";
    sun.direction = {0.0, -1.0, 0.0};
    sun.irradiance = {1.0, 1.0, 1.0};
    sun.runtime = true;
    s.lights.push_back(sun);
    scene::Bounds box;
    box.extend({-0.9, 0.5, -0.5});
    box.extend({1.1, 1.5, 0.5});
    s.probeVolumes.push_back(box);
    const test::TracedScene traced(std::move(s));
    const double spacing = 0.4;
    const lattice::ProbeField f = test::bakeField(traced.tracer, layerOptions(0, spacing));
    ASSERT_TRUE(f.hasEdgeDistances);
    ASSERT_TRUE(f.levels.empty());
    constexpr double kDirectionError = 0.02;        // 1 / cos(11.25°) − 1, rounded up
    const double searchError = spacing / 256.0;     // twice the bisection's last step
    int probes = 0;
    for (std::size_t i = 0; i < f.probeCapacity(); ++i) {
        if (!f.inLattice(i) || !(f.flags[i] & lattice::kProbeValid)) continue;
        const double x = f.layout.position(f.probeCoord(i)).x;
        const double want = std::clamp(x, -spacing, spacing);
        EXPECT_NEAR(f.edgeDistanceOf(i)[0], want, kDirectionError * std::abs(want) + searchError) << "probe at x = " << x;
        ++probes;
    }
    EXPECT_EQ(probes, 5 * 3 * 3);

    lattice::ProbeField blended = f; // what a file without the distances samples
    blended.hasEdgeDistances = false;
    blended.edgeDistance.clear();
    const runtime::ProbeVolume volume{lattice::ProbeField(f)};
    runtime::SampleOptions ro;
    ro.leakAware = false;
    const bake::SampleOptions bo{false, false};
    const double halfRamp = 0.5 * double(lattice::kShadowEdgeRamp) * spacing;
    double errorEdges = 0.0, errorBlended = 0.0;
    int points = 0;
    for (double x = -0.65; x <= 0.85; x += 0.01, ++points) {
        const glm::dvec3 p(x, 1.1, 0.13), up(0.0, 1.0, 0.0);
        const double exact = x > 0.0 ? 1.0 : 0.0;
        const double v = bake::sampleVisibility(f, p, up, bo)[0];
        float rv = 0.0f;
        volume.lightVisibility(glm::vec3(p), glm::vec3(up), ro, std::span<float>(&rv, 1));
        EXPECT_NEAR(rv, v, 1e-5) << "runtime against the bake's sampler at x = " << x;
        const float px = float(x), py = 1.1f, pz = 0.13f, nx = 0.0f, ny = 1.0f, nz = 0.0f;
        float r = 0.0f, g = 0.0f, b = 0.0f;
        volume.irradianceBatch({&px, 1}, {&py, 1}, {&pz, 1}, {&nx, 1}, {&ny, 1}, {&nz, 1}, {&r, 1}, {&g, 1}, {&b, 1}, ro);
        EXPECT_NEAR(r, v, 1e-5) << "the batch kernel at x = " << x << " (black surfaces: the sun's direct light alone)";
        if (std::abs(x) > halfRamp * (1.0 + kDirectionError) + searchError) {
            EXPECT_EQ(v, exact) << "x = " << x;
        }
        // Note [Light weights]: leak-aware sampling blends a light's edge distances without
        // the normal term, so a normal tilted towards the lit side does not move the edge
        // (nothing hides these points from the probes: the weights are the trilinear ones).
        const glm::dvec3 tilted(0.8, 0.6, 0.0);
        EXPECT_NEAR(bake::sampleVisibility(f, p, tilted, bake::SampleOptions{false, true})[0], v, 1e-9) << "leak-aware at x = " << x;
        runtime::SampleOptions lo;
        lo.leakAware = true;
        float rl = 0.0f;
        volume.lightVisibility(glm::vec3(p), glm::vec3(tilted), lo, std::span<float>(&rl, 1));
        EXPECT_NEAR(rl, v, 1e-5) << "the runtime, leak-aware, at x = " << x;
        const float tx = 0.8f, ty = 0.6f;
        volume.irradianceBatch({&px, 1}, {&py, 1}, {&pz, 1}, {&tx, 1}, {&ty, 1}, {&nz, 1}, {&r, 1}, {&g, 1}, {&b, 1}, lo);
        EXPECT_NEAR(r, 0.6 * v, 1e-5) << "the batch kernel, leak-aware, at x = " << x << " (the sun at cos 0.6)";
        errorEdges += std::abs(v - exact);
        errorBlended += std::abs(bake::sampleVisibility(blended, p, up, bo)[0] - exact);
    }
    std::printf("[ measure  ] straight shadow edge, %.1f m probes: mean |visibility error| %.4f with edge distances, %.4f blending fractions\n",
                spacing, errorEdges / points, errorBlended / points);
    // The ramp alone errs by a quarter of its width integrated over the edge (1 cm here), the
    // blend over most of a cell: at least 3× less error, whatever the points' extent.
    EXPECT_LT(errorEdges, errorBlended / 3.0);
}

TEST(LightLayers, DeterministicAndRoundTripped) {
    const test::TracedScene traced(test::tableScene(0.6, true));
    const bake::BakeOptions o = layerOptions(1);
    std::vector<std::uint8_t> one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = lattice::serializeProbeFile(test::bakeField(traced.tracer, o));
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = lattice::serializeProbeFile(test::bakeField(traced.tracer, o));
    }
    EXPECT_EQ(one, two);
    EXPECT_EQ(one[8], 7); // version 7: the file has shadow-edge distances (point, spot and sun lights)
    const lattice::ProbeField back = lattice::parseProbeFile(one, "layers.nprobe");
    EXPECT_EQ(lattice::serializeProbeFile(back), one);
    ASSERT_EQ(back.runtimeLights.size(), 3u);
    EXPECT_EQ(back.runtimeLights[1].type, lattice::RuntimeLightType::Spot);
    EXPECT_FLOAT_EQ(back.runtimeLights[1].cosOuter, float(std::cos(35.0 * kDegrees)));
    EXPECT_EQ(back.visibility.size(), back.probeCapacity() * 3);
    EXPECT_TRUE(back.hasEdgeDistances);
    EXPECT_EQ(back.edgeDistance.size(), back.probeCapacity() * 3);
}

// Extremes: a query exactly at a point light, a sun from below the horizon, and positions
// beyond float range or not a number (the runtime clamps them to the lattice): finite.
TEST(LightLayers, ExtremeQueriesStayFinite) {
    scene::Scene s = test::tableScene(0.5, true);
    s.lights[2].direction = glm::normalize(glm::dvec3(0.1, 1.0, 0.0)); // shining upwards, from below the floor
    const test::TracedScene traced(std::move(s));
    const lattice::ProbeField f = test::bakeField(traced.tracer, layerOptions(1));
    const runtime::ProbeVolume volume{lattice::ProbeField(f)};
    const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
    for (const glm::vec3 p : {glm::vec3(inf, 1.0f, 1.0f), glm::vec3(nan, nan, nan)}) {
        const glm::vec3 e = volume.irradiance(p, {0, 1, 0});
        for (int c = 0; c < 3; ++c) EXPECT_TRUE(std::isfinite(e[c])) << e[c];
    }
    for (const glm::vec3 p : {glm::vec3(2.0f, 2.6f, 2.0f), glm::vec3(3.6f, 2.8f, 0.6f), glm::vec3(1e6f, -1e6f, 0.0f)})
        for (const glm::vec3 n : {glm::vec3(0, 1, 0), glm::vec3(0, -1, 0), glm::vec3(0.0f)}) {
            const glm::vec3 e = volume.irradiance(p, n);
            // The bake's sampler takes non-zero normals only (the runtime reads zero as +Y).
            const glm::dvec3 b = bake::sampleIrradiance(f, glm::dvec3(p), n == glm::vec3(0.0f) ? glm::dvec3(0, 1, 0) : glm::dvec3(n), {});
            for (int c = 0; c < 3; ++c) {
                EXPECT_TRUE(std::isfinite(e[c])) << e[c];
                EXPECT_TRUE(std::isfinite(b[c])) << b[c];
            }
        }
}

namespace {

// The table scene's slab and table with two area lights instead: a 1 × 0.6 m ceiling panel
// above the table (emitting down) and a 15 cm sphere lamp off to one side.
scene::Scene panelScene(double albedo, bool runtime) {
    scene::Scene s = test::tableScene(albedo, false);
    s.lights.clear();
    scene::Light panel;
    panel.type = scene::LightType::Rect;
    panel.name = "panel";
    panel.corner = {1.5, 2.9, 1.7};
    panel.edgeU = {1.0, 0.0, 0.0};
    panel.edgeV = {0.0, 0.0, 0.6}; // edgeU × edgeV = −Y: down
    panel.radiance = {8.0, 8.0, 7.0};
    scene::Light ball;
    ball.type = scene::LightType::Sphere;
    ball.name = "ball";
    ball.center = {3.4, 2.0, 0.8};
    ball.radius = 0.15;
    ball.radiance = {30.0, 25.0, 20.0};
    for (scene::Light* l : {&panel, &ball}) {
        l->runtime = runtime;
        s.lights.push_back(*l);
    }
    return s;
}

} // namespace

// Sphere and rect lights as layers. With black surfaces nothing is baked (the SH and the
// capture gradients are zero: the lights' texels are not in them), and where every probe
// around a point sees all of both lights (above the table: visibility 1), the samplers give
// the closed forms' direct irradiance (float rounding, kFloatTolerance as for the delta lights); under
// the table's middle none sees the panel (visibility exactly 0). With albedo 0.6, the total
// against the reference at 40 points: within 15% mean (the bounce's L2 and 8² faces, as the
// delta lights' layer test) and clearly better than the same lights baked into the SH, whose
// near field the lattice cannot follow (measured and printed; the layer must gain at least a
// third of the baked error).
TEST(LightLayers, AreaLightsAsLayersAreExactAndBeatBakingThem) {
    constexpr double kFloatTolerance = 3e-5;
    const test::TracedScene black(panelScene(0.0, true));
    const lattice::ProbeField f = test::bakeField(black.tracer, layerOptions(0));
    ASSERT_EQ(f.runtimeLights.size(), 2u);
    EXPECT_EQ(f.runtimeLights[0].type, lattice::RuntimeLightType::Rect);
    EXPECT_EQ(f.runtimeLights[1].type, lattice::RuntimeLightType::Sphere);
    for (float v : f.sh) ASSERT_EQ(v, 0.0f); // nothing baked: the lights are the layers, the surfaces black
    bake::BakeOptions withGradients = layerOptions(0);
    withGradients.gradients = bake::GradientKind::Capture;
    withGradients.measuredGradients = false; // every probe's gradient is checked
    const lattice::ProbeField fg = test::bakeField(black.tracer, withGradients);
    for (float v : fg.gradients) ASSERT_EQ(v, 0.0f); // nor the lights' texels in the capture gradients
    const runtime::ProbeVolume volume{lattice::ProbeField(f)};
    SplitMix64 rng(13);
    double worst = 0.0;
    for (int k = 0; k < 100; ++k) {
        const glm::dvec3 p(1.4 + 1.2 * rng.uniform(), 1.45 + 0.9 * rng.uniform(), 1.4 + 1.2 * rng.uniform());
        const glm::dvec3 n = randomNormal(rng);
        glm::dvec3 want(0.0);
        for (const lattice::RuntimeLight& l : f.runtimeLights) want += glm::dvec3(lattice::directIrradiance(l, glm::vec3(p), glm::vec3(n)));
        const std::vector<double> vis = bake::sampleVisibility(f, p, n, {});
        for (double v : vis) ASSERT_NEAR(v, 1.0, 1e-6) << "above the table every probe sees both lights";
        const double floor = 1e-3 * glm::length(glm::dvec3(lattice::directIrradiance(f.runtimeLights[0], glm::vec3(p), {0, 1, 0})));
        worst = std::max({worst, relative(bake::sampleIrradiance(f, p, n, {}), want, floor),
                          relative(glm::dvec3(volume.irradiance(glm::vec3(p), glm::vec3(n))), want, floor)});
    }
    EXPECT_LE(worst, kFloatTolerance);
    for (const glm::dvec3 p : {glm::dvec3(2.0, 0.5, 2.0), glm::dvec3(1.9, 0.4, 2.1)}) EXPECT_EQ(bake::sampleVisibility(f, p, {0, 1, 0}, {})[0], 0.0);

    const test::TracedScene layered(panelScene(0.6, true)), baked(panelScene(0.6, false));
    const lattice::ProbeField g = test::bakeField(layered.tracer, layerOptions(6));
    const lattice::ProbeField h = test::bakeField(baked.tracer, layerOptions(6));
    reference::ReferenceOptions ro;
    ro.samples = 1024;
    std::vector<glm::dvec3> ps, ns, refs;
    double meanRef = 0.0;
    while (ps.size() < 40) {
        const glm::dvec3 p(0.3 + 3.4 * rng.uniform(), 0.1 + 2.6 * rng.uniform(), 0.3 + 3.4 * rng.uniform());
        const bool inTable = p.x > 1.15 && p.x < 2.85 && p.z > 1.15 && p.z < 2.85 && p.y > 0.95 && p.y < 1.25;
        if (inTable || glm::length(p - glm::dvec3(3.4, 2.0, 0.8)) < 0.25) continue;
        ps.push_back(p);
        ns.push_back(randomNormal(rng));
        refs.push_back(reference::irradiance(layered.tracer, p, ns.back(), ro).mean);
        meanRef += glm::length(refs.back()) / 40.0;
    }
    double errLayer = 0.0, errBaked = 0.0;
    for (std::size_t k = 0; k < ps.size(); ++k) {
        errLayer += relative(bake::sampleIrradiance(g, ps[k], ns[k], {}), refs[k], 0.1 * meanRef) / 40.0;
        errBaked += relative(bake::sampleIrradiance(h, ps[k], ns[k], {}), refs[k], 0.1 * meanRef) / 40.0;
    }
    std::printf("[ measure  ] panel and sphere lights over a table, albedo 0.6, 0.25 m probes: as layers %.1f%% mean, "
                "baked into the SH %.1f%% (40 points, reference 1024 paths)\n",
                100 * errLayer, 100 * errBaked);
    EXPECT_LE(errLayer, 0.15);
    EXPECT_LE(errLayer, errBaked * 2.0 / 3.0);
}

// Area-light extremes: a sphere light whose centre is a probe (the probe inside it sees none
// of it), a rect light inside the table top (hidden from everything: visibility 0), queries
// at the sphere's centre, on the rect and far outside: every value finite, visibility in
// [0, 1], and the rect inside the table lights nothing (hidden below it, facing away above).
// The file is the same on one thread as on the default two.
TEST(LightLayers, AreaLightExtremesStayFinite) {
    scene::Scene s = panelScene(0.5, true);
    s.lights[0].corner = {1.6, 1.1, 1.6}; // inside the table top (y 1.0 to 1.2)
    s.lights[0].edgeU = {0.8, 0.0, 0.0};
    s.lights[0].edgeV = {0.0, 0.0, 0.8};
    s.lights[1].center = {0.125, 0.125, 0.125}; // the first probe's position (0.25 m cells from 0)
    s.lights[1].radius = 0.05;
    const test::TracedScene traced(std::move(s));
    const lattice::ProbeField f = test::bakeField(traced.tracer, layerOptions(1));
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        EXPECT_EQ(lattice::serializeProbeFile(test::bakeField(traced.tracer, layerOptions(1))), lattice::serializeProbeFile(f))
            << "the same bytes on one thread as on two";
    }
    for (std::size_t i = 0; i < f.probeCapacity(); ++i) {
        if (!f.inLattice(i)) continue;
        for (std::size_t l = 0; l < 2; ++l) {
            const float v = f.visibilityOf(i)[l];
            ASSERT_TRUE(v >= 0.0f && v <= 1.0f) << "probe " << i << " light " << l << ": " << v;
        }
        // Below the rect (its emitting side) the table hides it; above, it faces away (direct 0).
        const glm::vec3 pos = glm::vec3(f.layout.position(f.probeCoord(i)));
        if ((f.flags[i] & lattice::kProbeValid) && pos.y < 1.0f) {
            EXPECT_EQ(f.visibilityOf(i)[0], 0.0f) << "the rect inside the table is hidden from probe " << i;
        }
        if (pos.y > 1.2f) {
            EXPECT_EQ(lattice::directIrradiance(f.runtimeLights[0], pos, {0, -1, 0}), glm::vec3(0.0f));
        }
    }
    const runtime::ProbeVolume volume{lattice::ProbeField(f)};
    const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
    for (const glm::vec3 p : {glm::vec3(0.125f), glm::vec3(2.0f, 1.1f, 2.0f), glm::vec3(1e6f, -1e6f, 0.0f), glm::vec3(inf, 1.0f, 1.0f),
                              glm::vec3(nan, nan, nan)})
        for (const glm::vec3 n : {glm::vec3(0, 1, 0), glm::vec3(0, -1, 0), glm::vec3(0.0f)}) {
            const glm::vec3 e = volume.irradiance(p, n);
            for (int c = 0; c < 3; ++c) EXPECT_TRUE(std::isfinite(e[c])) << e[c]; // (L2 SH may ring slightly below 0)
            if (std::isfinite(p.x)) {
                const glm::dvec3 b = bake::sampleIrradiance(f, glm::dvec3(p), n == glm::vec3(0.0f) ? glm::dvec3(0, 1, 0) : glm::dvec3(n), {});
                for (int c = 0; c < 3; ++c) EXPECT_TRUE(std::isfinite(b[c])) << b[c];
            }
        }
}
