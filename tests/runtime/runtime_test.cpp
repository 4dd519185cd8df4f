// The runtime sampler (float, GLM and std only) against the bake's double-precision sampler
// on real bakes, and its edge behaviour: fade outside, bad files, batches, threads.
#include "scene_builders.h"
#include "test_data.h"

#include <nimbus/bake/bake.h>
#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/runtime/probe_volume.h>
#include <nimbus/scene/ray_tracer.h>

#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <fstream>
#include <numbers>

using namespace nimbus;

namespace {
constexpr double kPi = std::numbers::pi;

const lattice::ProbeField& cornellField() {
    static const lattice::ProbeField f = [] {
        const scene::Scene s = scene::loadScene(std::filesystem::path(NIMBUS_SOURCE_DIR) / "scenes/cornell_box/cornell_box.json");
        const scene::RayTracer t(s);
        bake::BakeOptions o;
        o.spacing = 0.1;
        o.cubeRes = 8;
        o.bounces = 2;
        o.gradients = bake::GradientKind::Lattice;
        o.errorPoints = 0;
        bake::BakeReport r;
        return bake::bake(t, o, r);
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
    bake::BakeOptions o;
    o.spacing = 0.5;
    o.cubeRes = 8;
    o.bounces = 30;
    o.tolerance = 1e-4;
    o.errorPoints = 0;
    bake::BakeReport r;
    const runtime::ProbeVolume v(bake::bake(t, o, r));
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
