// The sky layer (ProbeField::sky): with the environment marked "bake": "layer" the probes keep
// the sky's direct light on its own, so that a runtime relights them under a brighter, dimmer
// or tinted sky without a rebake. Where the bake has no bounce the probes are linear in the
// sky, so a relit bake must equal a rebake under the new sky to float rounding; with bounces
// the sky's bounced light keeps its baked intensity, and the test measures what that costs.
#include "bake_fixture.h"
#include "scene_builders.h"

#include <nimbus/bake/bake.h>
#include <nimbus/bake/sample.h>
#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/runtime/probe_volume.h>
#include <nimbus/sh/convolution.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

using namespace nimbus;

namespace {

// A 6 m floor slab, a table (a 1.6 m top, 1 m up) and a 2.5 m wall under the CIE clear sky
// (marked as a layer), with a baked point lamp that relighting the sky must leave alone.
// `skyScale` multiplies the sky (zenith and ground; the CIE sky is linear in both).
scene::Scene skyScene(double albedo, const glm::dvec3& skyScale) {
    scene::Scene s;
    s.materials.push_back(test::material("grey", glm::dvec3(albedo)));
    s.meshes.push_back(test::boxMesh({-1, -0.1, -1}, {5, 0, 5}, false, 0));
    s.meshes.push_back(test::boxMesh({1.2, 1.0, 1.2}, {2.8, 1.2, 2.8}, false, 0));
    s.meshes.push_back(test::boxMesh({3.4, 0.0, -1.0}, {3.6, 2.5, 5.0}, false, 0));
    scene::Light lamp;
    lamp.type = scene::LightType::Point;
    lamp.name = "lamp";
    lamp.position = {2.0, 2.6, 2.0};
    lamp.intensity = {8.0, 7.0, 6.0};
    s.lights.push_back(lamp);
    s.environment.type = scene::EnvironmentType::Sky;
    s.environment.sunDirection = glm::normalize(glm::dvec3(0.4, 0.7, 0.3));
    s.environment.zenith = glm::dvec3(0.6, 0.8, 1.2) * skyScale;
    s.environment.ground = glm::dvec3(0.15) * skyScale;
    s.environment.layer = true;
    scene::Bounds box;
    box.extend({0.0, 0.05, 0.0});
    box.extend({4.0, 3.0, 4.0});
    s.probeVolumes.push_back(box);
    return s;
}

bake::BakeOptions skyOptions(int bounces) {
    bake::BakeOptions o = test::bakeOptions(0.5, 8, bounces);
    o.gradients = bake::GradientKind::None;
    return o;
}

// A tint that brightens blue, dims red and leaves green nearly alone: every channel moves.
const glm::dvec3 kTint(0.3, 0.9, 2.5);

// Mean relative error of `a` against `b` (runtime irradiance, default sampling) at random
// points and normals in the probe box, floored at 10% of the mean irradiance as the bake's
// report is.
double meanRelative(const runtime::ProbeVolume& a, const runtime::ProbeVolume& b, int points) {
    SplitMix64 rng(7);
    std::vector<glm::vec3> pa, pb;
    double mean = 0.0;
    for (int i = 0; i < points; ++i) {
        const glm::vec3 p(float(4.0 * rng.uniform()), float(0.1 + 2.8 * rng.uniform()), float(4.0 * rng.uniform()));
        const glm::vec3 n = glm::normalize(glm::vec3(float(rng.uniform() - 0.5), float(rng.uniform() - 0.5), float(rng.uniform() - 0.5)) + glm::vec3(1e-3f));
        pa.push_back(a.irradiance(p, n));
        pb.push_back(b.irradiance(p, n));
        mean += double(pb.back().x + pb.back().y + pb.back().z) / 3.0 / points;
    }
    double sum = 0.0;
    for (std::size_t i = 0; i < pa.size(); ++i) {
        const double la = double(pa[i].x + pa[i].y + pa[i].z) / 3.0, lb = double(pb[i].x + pb[i].y + pb[i].z) / 3.0;
        sum += std::abs(la - lb) / std::max(lb, 0.1 * mean);
    }
    return sum / double(pa.size());
}

} // namespace

// Without bounces a probe's SH is linear in the sky: the bake under the tinted sky and the
// first bake relit by the tint agree to float rounding. Tolerance kRelit = 1e-5 of each probe's
// largest coefficient: both are float32 (2^-24 ≈ 6e-8 a rounding) after a few roundings
// each (texel, projection sum, storage, the relight); a physical error would be ≥ 1e-2.
TEST(SkyLayer, RelitProbesEqualARebakeUnderTheNewSkyWithoutBounces) {
    constexpr double kRelit = 1e-5;
    const test::TracedScene a(skyScene(0.6, glm::dvec3(1.0))), b(skyScene(0.6, kTint));
    const lattice::ProbeField fa = test::bakeField(a.tracer, skyOptions(0));
    const lattice::ProbeField fb = test::bakeField(b.tracer, skyOptions(0));
    ASSERT_TRUE(fa.hasSky);
    ASSERT_EQ(fa.flags, fb.flags) << "the sky does not move or invalidate probes";
    lattice::ProbeField relit = fa;
    lattice::relightSky(relit, lattice::levelSH(fa), glm::vec3(kTint));
    const std::size_t n3 = std::size_t(fa.coefficientCount()) * 3;
    double worst = 0.0, unrelitWorst = 0.0, skyShare = 0.0;
    std::size_t valid = 0;
    for (std::size_t i = 0; i < fa.probeCapacity(); ++i) {
        if (!fa.inLattice(i) || !(fa.flags[i] & lattice::kProbeValid)) continue;
        ++valid;
        double scale = 0.0;
        for (std::size_t k = 0; k < n3; ++k) scale = std::max(scale, std::abs(double(fb.sh[i * n3 + k])));
        for (std::size_t k = 0; k < n3; ++k) {
            worst = std::max(worst, std::abs(double(relit.sh[i * n3 + k]) - double(fb.sh[i * n3 + k])) / scale);
            unrelitWorst = std::max(unrelitWorst, std::abs(double(fa.sh[i * n3 + k]) - double(fb.sh[i * n3 + k])) / scale);
            // The sky layer itself scales with the sky.
            EXPECT_NEAR(double(fb.sky[i * n3 + k]), kTint[int(k % 3)] * double(fa.sky[i * n3 + k]), kRelit * scale) << "probe " << i;
        }
        skyShare += double(fa.sky[i * n3]) / std::max(1e-30, double(fa.sh[i * n3])); // of the red DC
    }
    ASSERT_GT(valid, 100u);
    EXPECT_LT(worst, kRelit);
    EXPECT_GT(unrelitWorst, 0.3) << "the tint must change the probes, else the comparison proves nothing";
    // The runtime relights the same way and samples the same result.
    runtime::ProbeVolume va(fa);
    const runtime::ProbeVolume vb(fb);
    const double before = meanRelative(va, vb, 300);
    va.relightSky(glm::vec3(kTint));
    const double after = meanRelative(va, vb, 300);
    EXPECT_LT(after, 1e-4) << "runtime irradiance after relighting, against the rebake";
    EXPECT_GT(before, 0.2);
    std::printf("[ measure  ] sky layer, no bounce, tint (%.1f, %.1f, %.1f): probe SH within %.2g of a rebake (unrelit %.2f); "
                "runtime irradiance %.2g mean (unrelit %.3f); sky %.0f%% of the red DC on average\n",
                kTint.x, kTint.y, kTint.z, worst, unrelitWorst, after, before, 100.0 * skyShare / double(valid));
}

// With bounces the sky's bounced light is not relit. Measured, and bounded by what it is
// at most: the relit error is below the bounced sky's share of the light, far below the
// unrelit error. Bound kBounceShare = 0.5 of the unrelit error: the sky's direct light is
// most of the light here (the floor and table bounce a fraction albedo·(1 − openness)).
TEST(SkyLayer, WithBouncesTheRelitErrorIsTheBouncedSkysShare) {
    constexpr double kBounceShare = 0.5;
    const test::TracedScene a(skyScene(0.7, glm::dvec3(1.0))), b(skyScene(0.7, kTint));
    const lattice::ProbeField fa = test::bakeField(a.tracer, skyOptions(8));
    runtime::ProbeVolume va(fa);
    const runtime::ProbeVolume vb(test::bakeField(b.tracer, skyOptions(8)));
    const double before = meanRelative(va, vb, 300);
    va.relightSky(glm::vec3(kTint));
    const double after = meanRelative(va, vb, 300);
    EXPECT_LT(after, kBounceShare * before);
    EXPECT_GT(after, 1e-4) << "the bounce is not relit: if this were exact the test would be measuring nothing";
    // Relighting to the baked sky gives back the bake exactly.
    va.relightSky(glm::vec3(1.0f));
    EXPECT_EQ(va.field().sh, fa.sh);
    std::printf("[ measure  ] sky layer, 8 bounces at albedo 0.7, tint (%.1f, %.1f, %.1f): relit %.1f%% mean from a rebake "
                "(unrelit %.1f%%)\n", kTint.x, kTint.y, kTint.z, 100.0 * after, 100.0 * before);
}

// The layer's own irradiance (what `nimbus sample --json` prints) is the sky's direct light:
// its SH convolved at the point, times the scale; a field without a sky layer has none and
// refuses to be relit.
TEST(SkyLayer, SkyIrradianceIsTheLayersShareAndScales) {
    const test::TracedScene a(skyScene(0.6, glm::dvec3(1.0)));
    bake::BakeOptions o = skyOptions(2);
    const lattice::ProbeField f = test::bakeField(a.tracer, o);
    runtime::ProbeVolume v(f);
    const glm::vec3 p(1.0f, 2.0f, 3.0f), up(0.0f, 1.0f, 0.0f);
    runtime::SampleOptions trilinear;
    trilinear.leakAware = false;
    const sh::RadianceSH sky = bake::sampleSky(f, glm::dvec3(p), glm::dvec3(up), bake::SampleOptions{false, false});
    const glm::dvec3 expected = sh::irradiance(sky, glm::dvec3(up));
    const glm::vec3 got = v.skyIrradiance(p, up, trilinear);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(double(got[c]), expected[c], 1e-5 * expected[c]) << "channel " << c;
    const glm::vec3 total = v.irradiance(p, up, trilinear);
    EXPECT_GT(total.z, got.z) << "the lamp and the bounce add to the sky";
    v.relightSky(glm::vec3(2.0f));
    const glm::vec3 doubled = v.skyIrradiance(p, up, trilinear);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(double(doubled[c]), 2.0 * double(got[c]), 1e-5 * double(got[c]));
    EXPECT_NEAR(double(v.irradiance(p, up, trilinear).z - total.z), double(got.z), 1e-4 * double(total.z)) << "the relit total gains the sky's share";
    EXPECT_THROW(v.relightSky(glm::vec3(1.0f, -0.5f, 1.0f)), InvalidArgument);

    scene::Scene plain = skyScene(0.6, glm::dvec3(1.0));
    plain.environment.layer = false;
    const test::TracedScene c(plain);
    runtime::ProbeVolume pv(test::bakeField(c.tracer, skyOptions(0)));
    EXPECT_FALSE(pv.hasSky());
    EXPECT_EQ(pv.skyIrradiance(p, up), glm::vec3(0.0f));
    EXPECT_THROW(pv.relightSky(glm::vec3(2.0f)), InvalidArgument);
}
