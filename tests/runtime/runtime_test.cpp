// The runtime sampler (float, GLM and std only) against the bake's double-precision sampler
// on real bakes, and its edge behaviour: fade outside, bad files, batches, threads.
#include "probe_builders.h"
#include "bake_fixture.h"
#include "scene_builders.h"
#include "test_data.h"

#include <nimbus/bake/bake.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/lattice/probe_file_writer.h>
#include <nimbus/runtime/probe_volume.h>
#include <nimbus/scene/ray_tracer.h>

#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <fstream>

using namespace nimbus;

namespace {

const lattice::ProbeField& cornellField() {
    static const lattice::ProbeField f = [] {
        const test::TracedScene traced("cornell_box");
        const scene::RayTracer& t = traced.tracer;
        bake::BakeOptions o = test::bakeOptions(0.1, 8, 2);
        o.gradients = bake::GradientKind::Lattice;
        o.measuredGradients = false; // on every probe: the samplers' agreement is the subject
        return test::bakeField(t, o);
    }();
    return f;
}
} // namespace

// Float against double on the same field: the runtime's basis and blending are the bake's in
// single precision, so they agree to float rounding (1e-4 relative of the irradiance scale).
TEST(Runtime, MatchesTheBakeSamplerEverywhere) {
    const lattice::ProbeField& f = cornellField();
    const runtime::ProbeVolume volume(f);
    SplitMix64 rng(5);
    double scale = 0.0;
    for (bool gradients : {false, true})
        for (bool leak : {false, true})
            for (int k = 0; k < 200; ++k) {
                // Including points outside the lattice (clamped) and near walls.
                const glm::dvec3 p(-0.05 + 0.66 * rng.uniform(), -0.05 + 0.65 * rng.uniform(), -0.05 + 0.66 * rng.uniform());
                const double z = 1 - 2 * rng.uniform(), phi = 2 * kPi * rng.uniform();
                const glm::dvec3 n(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z);
                const glm::dvec3 ref = bake::sampleIrradiance(f, p, n, {gradients, leak});
                const glm::vec3 got = volume.irradiance(glm::vec3(p), glm::vec3(n), {gradients, leak});
                scale = std::max(scale, glm::length(ref));
                for (int c = 0; c < 3; ++c)
                    ASSERT_NEAR(double(got[c]), ref[c], 1e-4 * std::max(1.0, glm::length(ref)))
                        << "gradients " << gradients << " leak " << leak << " point " << k;
            }
    EXPECT_GT(scale, 0.1);
}

TEST(Runtime, FurnaceIsUniform) {
    const scene::Scene s = test::furnace(0.5, 1.0);
    const scene::RayTracer t(s);
    bake::BakeOptions o = test::bakeOptions(0.5, 8, 30);
    o.tolerance = 1e-4;
    const runtime::ProbeVolume v(test::bakeField(t, o));
    for (const glm::vec3 p : {glm::vec3(0.0f), glm::vec3(0.7f, -0.3f, 0.1f)})
        EXPECT_NEAR(v.irradiance(p, {0, 1, 0}).x, 2 * kPi, 0.01 * 2 * kPi);
}

TEST(Runtime, FadesToTheFallbackOutside) {
    runtime::ProbeVolume v(cornellField());
    std::vector<glm::vec3> ambient(std::size_t(v.order() * v.order()), glm::vec3(0.0f));
    ambient[0] = glm::vec3(float(std::sqrt(4 * kPi))); // radiance 1 everywhere: E = π
    v.setFallback(ambient);
    runtime::SampleOptions o;
    o.outside = runtime::Outside::Fade;
    o.fadeDistance = 0.5f;
    // Far outside: the fallback exactly.
    EXPECT_NEAR(v.irradiance({5.0f, 0.3f, 0.3f}, {0, 1, 0}, o).x, kPi, 1e-4);
    // Inside: untouched by the fallback.
    EXPECT_EQ(v.irradiance({0.3f, 0.3f, 0.3f}, {0, 1, 0}, o), v.irradiance({0.3f, 0.3f, 0.3f}, {0, 1, 0}));
    EXPECT_THROW(v.setFallback({glm::vec3(1.0f)}), InvalidArgument);
}

TEST(Runtime, BatchesAndThreadsAgreeWithSingleQueries) {
    const runtime::ProbeVolume v(cornellField());
    const std::size_t n = 4096;
    std::vector<float> px(n), py(n), pz(n), nx(n, 0.0f), ny(n, 1.0f), nz(n, 0.0f), r(n), g(n), b(n);
    for (std::size_t i = 0; i < n; ++i) {
        px[i] = 0.55f * float(i % 16) / 16.0f;
        py[i] = 0.55f * float((i / 16) % 16) / 16.0f;
        pz[i] = 0.55f * float(i / 256) / 16.0f;
    }
    v.irradianceBatch(px, py, pz, nx, ny, nz, r, g, b);
    std::vector<float> tr(n);
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) { tr[i] = v.irradiance({px[i], py[i], pz[i]}, {0, 1, 0}).x; });
    for (std::size_t i = 0; i < n; ++i) {
        const glm::vec3 e = v.irradiance({px[i], py[i], pz[i]}, {0, 1, 0});
        EXPECT_EQ(r[i], e.x);
        EXPECT_EQ(b[i], e.z);
        EXPECT_EQ(tr[i], e.x);
    }
    EXPECT_THROW(v.irradianceBatch(px, py, pz, nx, ny, std::span<const float>(nz).first(3), r, g, b), InvalidArgument);
}

TEST(Runtime, BadFilesAreClearErrors) {
    const auto dir = test::scratchDir("runtime");
    std::ofstream(dir / "junk.nprobe") << "junk";
    EXPECT_THROW(runtime::ProbeVolume::load(dir / "junk.nprobe"), FileError);
    EXPECT_THROW(runtime::ProbeVolume::load(dir / "missing.nprobe"), FileError);
    lattice::writeProbeFile(dir / "ok.nprobe", cornellField());
    EXPECT_EQ(runtime::ProbeVolume::load(dir / "ok.nprobe").order(), 3);
    std::filesystem::remove_all(dir);
}

namespace {
using test::randomDirection;
using test::syntheticField;
} // namespace

// Note [Bounded gradients], in closed form: two probes a metre apart on x, L0 = 0 at x = 0
// (no gradient) and L0 = 1 at x = 1 with a slope of 10 per metre (a lamp's 1/r² seen from
// its near probe). At x = t the far corner extrapolates to 1 − 10 (1 − t), clamped to the
// cell's [0, 1]: L0(t) = t · max(0, 1 − 10 (1 − t)); unbounded it would be t (1 − 10 (1 − t)),
// −2 at the cell's middle. And a constant field with large random gradients samples as the
// constant everywhere. The bake's sampler, the scalar path and the batch kernel all agree.
// kRounding: float against the closed form, values O(1).
TEST(Runtime, GradientsAreBoundedByTheCellsCorners) {
    constexpr double kRounding = 1e-5;
    lattice::ProbeField f;
    f.order = 1;
    f.layout.origin = glm::dvec3(0.0);
    f.layout.spacing = 1.0;
    f.layout.dims = glm::ivec3(2, 1, 1);
    f.hasGradients = true;
    f.allocate({glm::ivec3(0)});
    const std::size_t near = std::size_t(f.probeIndex({0, 0, 0})), far = std::size_t(f.probeIndex({1, 0, 0}));
    f.flags[near] = f.flags[far] = lattice::kProbeValid;
    for (int ch = 0; ch < 3; ++ch) {
        f.shOf(far)[ch] = 1.0f;
        f.gradientOf(far)[3 * ch] = 10.0f; // ∂/∂x
    }
    const runtime::ProbeVolume v(f);
    const double y0E = kPi * 0.28209479177387814; // Â_0 Y_0: irradiance per unit L0
    for (const double t : {0.0, 0.3, 0.5, 0.9, 0.95, 1.0}) {
        const double expected = t * std::max(0.0, 1.0 - 10.0 * (1.0 - t));
        const glm::vec3 p(float(t), 0.0f, 0.0f), n(0.0f, 1.0f, 0.0f);
        const runtime::SampleOptions o{true, false};
        std::vector<glm::vec3> sh(1);
        v.radianceSH(p, n, o, sh);
        EXPECT_NEAR(double(sh[0].x), expected, kRounding) << "t " << t;
        EXPECT_NEAR(bake::sampleRadiance(f, glm::dvec3(p), glm::dvec3(n), {true, false})[0].x, expected, kRounding) << "t " << t;
        float px = p.x, py = 0, pz = 0, nx = 0, ny = 1, nz = 0, r = 0, g = 0, b = 0;
        v.irradianceBatch({&px, 1}, {&py, 1}, {&pz, 1}, {&nx, 1}, {&ny, 1}, {&nz, 1}, {&r, 1}, {&g, 1}, {&b, 1}, o);
        EXPECT_NEAR(double(r), y0E * expected, kRounding) << "t " << t;
    }

    lattice::ProbeField c = syntheticField(3, glm::ivec3(9, 6, 7), 41, {0.0, 0.0, 0.2});
    for (std::size_t i = 0; i < c.probeCapacity(); ++i)
        for (int j = 0; j < 27; ++j) c.shOf(i)[j] = 0.1f * float(j % 7) - 0.2f;
    for (float& g : c.gradients) g *= 25.0f;
    const runtime::ProbeVolume cv(c);
    SplitMix64 rng(42);
    std::vector<float> in[6], out[3];
    for (int k = 0; k < 64; ++k) {
        const glm::vec3 p = glm::vec3(c.layout.origin) + 0.4f * glm::vec3(8, 5, 6) * glm::vec3(float(rng.uniform()), float(rng.uniform()), float(rng.uniform()));
        const glm::vec3 n = randomDirection(rng);
        for (int a = 0; a < 3; ++a) in[a].push_back(p[a]), in[3 + a].push_back(n[a]);
    }
    for (auto& o : out) o.resize(in[0].size());
    for (bool leak : {false, true}) {
        cv.irradianceBatch(in[0], in[1], in[2], in[3], in[4], in[5], out[0], out[1], out[2], {true, leak});
        for (std::size_t k = 0; k < in[0].size(); ++k) {
            const glm::vec3 p(in[0][k], in[1][k], in[2][k]), n(in[3][k], in[4][k], in[5][k]);
            const glm::vec3 constant = cv.irradiance(p, n, {false, leak});
            const glm::vec3 scalar = cv.irradianceScalar(p, n, {true, leak});
            const glm::dvec3 baked = bake::sampleIrradiance(c, glm::dvec3(p), glm::dvec3(n), {true, leak});
            for (int ch = 0; ch < 3; ++ch) {
                ASSERT_NEAR(double(scalar[ch]), double(constant[ch]), kRounding) << "point " << k << " leak " << leak;
                ASSERT_NEAR(baked[ch], double(constant[ch]), kRounding) << "point " << k << " leak " << leak;
                ASSERT_NEAR(double(out[ch][k]), double(constant[ch]), kRounding) << "point " << k << " leak " << leak;
            }
        }
    }
}

