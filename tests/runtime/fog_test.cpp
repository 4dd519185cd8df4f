// Fog lit by the probes (ProbeVolume::inScattering, issue 19): what a medium scatters towards
// the eye from the interpolated radiance SH convolved with the Henyey–Greenstein phase, plus the
// runtime lights exactly. Closed forms first (a uniform field scatters itself whatever the
// phase), then the zonal-harmonic convolution against quadrature of the interpolated SH, then
// the whole against the reference path tracer's in-scattering in a lit room, the C API and bad
// input.
#include "bake_fixture.h"
#include "probe_builders.h"
#include "scene_builders.h"

#include <nimbus/bake/bake.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/core/sampling.h>
#include <nimbus/reference/path_tracer.h>
#include <nimbus/runtime/froxels.h>
#include <nimbus/runtime/probe_volume.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/windowing.h>
#include <nimbus_runtime.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

using namespace nimbus;

using test::randomDirection;

namespace {

// A point inside the synthetic fields' lattice (origin (−1, 0.5, 2), spacing 0.4).
glm::vec3 insidePoint(SplitMix64& rng, const glm::ivec3& dims) {
    return glm::vec3(float(-1.0 + 0.4 * (dims.x - 1) * rng.uniform()), float(0.5 + 0.4 * (dims.y - 1) * rng.uniform()),
                     float(2.0 + 0.4 * (dims.z - 1) * rng.uniform()));
}

} // namespace

// A field whose every probe holds the same radiance SH of band 0 (uniform radiance L): the
// phase integrates to one, so S = L for any g and view, whatever the leak-aware weights; to
// kFloat = 1e-6 relative (float sums of eight weighted corners).
TEST(Fog, UniformRadianceScattersItselfWhateverThePhase) {
    constexpr double kFloat = 1e-6;
    lattice::ProbeField f = test::syntheticField(3, {5, 4, 4}, 5);
    for (float& v : f.gradients) v = 0.0f;
    const int n = f.coefficientCount();
    for (std::size_t i = 0; i < f.probeCapacity(); ++i)
        for (int k = 0; k < n; ++k)
            for (int ch = 0; ch < 3; ++ch) f.sh[(i * std::size_t(n) + std::size_t(k)) * 3 + std::size_t(ch)] = k == 0 ? float(std::sqrt(4 * kPi) * (ch + 1)) : 0.0f;
    const runtime::ProbeVolume v(std::move(f));
    SplitMix64 rng(3);
    for (const float g : {-0.6f, 0.0f, 0.5f, 0.85f, 0.99f})
        for (int i = 0; i < 20; ++i) {
            const glm::vec3 s = v.inScattering(insidePoint(rng, {5, 4, 4}), randomDirection(rng), g);
            for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(s[ch], ch + 1.0, kFloat * (ch + 1)) << "g " << g;
        }
}

// The zonal-harmonic convolution against brute force: on random fields of orders 2 to 4 (with
// gradients and leak-aware weights), at random points and views, S against ∫ p_HG(ω·v) L(ω) dω
// of the interpolated radiance SH (radianceSH, Layer::Baked) by 100,000 Fibonacci directions
// in double, within kQuadrature = 1e-4 of the SH's largest value at the point (measured 5.6e-7
// at worst; the quadrature of the g = 0.85 lobe and float rounding).
TEST(Fog, PhaseConvolutionMatchesQuadrature) {
    constexpr double kQuadrature = 1e-4;
    const std::vector<glm::dvec3> dirs = sh::fibonacciSphere(100000);
    double worst = 0.0;
    for (const int order : {2, 3, 4}) {
        const runtime::ProbeVolume v(test::syntheticField(order, {5, 4, 4}, std::uint64_t(order) + 20));
        const int n = order * order;
        SplitMix64 rng(static_cast<std::uint64_t>(order));
        for (const float g : {0.0f, 0.5f, 0.85f, -0.4f})
            for (int i = 0; i < 6; ++i) {
                const glm::vec3 p = insidePoint(rng, {5, 4, 4}), view = randomDirection(rng);
                std::vector<glm::vec3> L(static_cast<std::size_t>(n));
                runtime::SampleOptions baked;
                baked.layer = lattice::Layer::Baked;
                v.radianceSH(p, glm::vec3(0.0f), baked, L);
                std::vector<double> y(static_cast<std::size_t>(n));
                glm::dvec3 want(0.0);
                double largest = 0.0;
                for (const glm::dvec3& w : dirs) {
                    sh::evalBasis(order, w, y);
                    glm::dvec3 radiance(0.0);
                    for (int k = 0; k < n; ++k) radiance += glm::dvec3(L[std::size_t(k)]) * y[std::size_t(k)];
                    largest = std::max(largest, glm::length(radiance));
                    want += radiance * (henyeyGreenstein(glm::dot(w, glm::dvec3(view)), double(g)) * 4.0 * kPi / double(dirs.size()));
                }
                const glm::dvec3 got(v.inScattering(p, view, g));
                const double err = glm::length(got - want) / largest;
                worst = std::max(worst, err);
                EXPECT_LE(err, kQuadrature) << "order " << order << ", g " << g;
            }
    }
    std::printf("[ measure  ] in-scattering against quadrature: %.2g of the radiance at worst\n", worst);
}

// The fog of a lit room against the reference path tracer: the table scene (albedo 0.6, a
// lamp, a spot and a sun as runtime lights), probes every 0.25 m, 30 points in the air and
// random views, g = 0, 0.5 and 0.85; the error of S (mean over the points of |S − S_ref| /
// max(|S_ref|, 10% of the mean); the reference 2,048 paths a point) within kRoom = 5% for
// g ≤ 0.5 (measured 1.5% and 2.3%) and kForwardRoom = 30% at g = 0.85 (measured 23%: the
// order-3 SH holds bands 0–2 of the bounced light, and the phase's band 3 still weighs
// 0.85³ = 0.61), and below the same room with the lights baked into the SH (measured 3.7%,
// 20% and 206%: the SH cannot hold a lamp's lobe, so the runtime lights are what keeps it).
TEST(Fog, AgainstThePathTracerInALitRoom) {
    constexpr double kRoom = 0.05, kForwardRoom = 0.30;
    const test::TracedScene traced(test::tableScene(0.6, true));
    const test::TracedScene bakedScene(test::tableScene(0.6, false));
    bake::BakeOptions bo = test::bakeOptions(0.25, 8, 6);
    bo.gradients = bake::GradientKind::None;
    const runtime::ProbeVolume layered(test::bakeField(traced.tracer, bo));
    const runtime::ProbeVolume baked(test::bakeField(bakedScene.tracer, bo));
    reference::ReferenceOptions ro;
    ro.samples = 2048;
    SplitMix64 rng(17);
    std::vector<std::pair<glm::dvec3, glm::dvec3>> pts;
    while (pts.size() < 30) {
        const glm::dvec3 p(0.3 + 3.4 * rng.uniform(), 0.1 + 2.3 * rng.uniform(), 0.3 + 3.4 * rng.uniform());
        const bool inTable = p.x > 1.15 && p.x < 2.85 && p.z > 1.15 && p.z < 2.85 && p.y > 0.95 && p.y < 1.25;
        if (inTable || glm::length(p - glm::dvec3(2.0, 2.6, 2.0)) < 0.3) continue;
        pts.emplace_back(p, glm::dvec3(randomDirection(rng)));
    }
    for (const double g : {0.0, 0.5, 0.85}) {
        std::vector<glm::dvec3> want;
        double mean = 0.0;
        for (const auto& [p, view] : pts) {
            ro.seed = want.size() + 1;
            want.push_back(reference::inScattering(traced.tracer, p, view, g, ro).mean);
            mean += glm::length(want.back()) / double(pts.size());
        }
        double errLayered = 0.0, errBaked = 0.0;
        for (std::size_t i = 0; i < pts.size(); ++i) {
            const double floor = std::max(glm::length(want[i]), 0.1 * mean);
            errLayered += glm::length(glm::dvec3(layered.inScattering(glm::vec3(pts[i].first), glm::vec3(pts[i].second), float(g))) - want[i]) / floor / double(pts.size());
            errBaked += glm::length(glm::dvec3(baked.inScattering(glm::vec3(pts[i].first), glm::vec3(pts[i].second), float(g))) - want[i]) / floor / double(pts.size());
        }
        std::printf("[ measure  ] table room, g %.2f: in-scattering %.1f%% off the reference with runtime lights, %.1f%% with the lights baked\n", g,
                    100 * errLayered, 100 * errBaked);
        EXPECT_LE(errLayered, g > 0.5 ? kForwardRoom : kRoom) << "g " << g;
        EXPECT_LE(errLayered, errBaked + 0.01) << "g " << g;
    }
}

// The batch (the kernel) gives what one point at a time does to float rounding
// (Runtime.FogBatchMatchesTheScalarPath checks every option; kRounding as there), and the C API
// what the batch does, bit for bit; bad input is a named error, and the C API returns it
// instead of stopping.
TEST(Fog, BatchAndCApiAgreeAndRefuseBadInput) {
    const lattice::ProbeField f = test::syntheticField(3, {5, 4, 4}, 9);
    const runtime::ProbeVolume v(f);
    SplitMix64 rng(5);
    const std::size_t count = 37;
    std::vector<float> px(count), py(count), pz(count), vx(count), vy(count), vz(count), r(count), g(count), b(count);
    for (std::size_t i = 0; i < count; ++i) {
        const glm::vec3 p = insidePoint(rng, {5, 4, 4}), d = randomDirection(rng) * 3.0f; // not unit
        px[i] = p.x, py[i] = p.y, pz[i] = p.z, vx[i] = d.x, vy[i] = d.y, vz[i] = d.z;
    }
    constexpr double kRounding = 1e-4;
    v.inScatteringBatch(px, py, pz, vx, vy, vz, 0.7f, r, g, b);
    for (std::size_t i = 0; i < count; ++i) {
        const glm::vec3 s = v.inScattering({px[i], py[i], pz[i]}, {vx[i], vy[i], vz[i]}, 0.7f);
        const double tol = kRounding * std::max(1.0, double(glm::length(s)));
        EXPECT_NEAR(r[i], s.x, tol);
        EXPECT_NEAR(g[i], s.y, tol);
        EXPECT_NEAR(b[i], s.z, tol);
    }
    EXPECT_THROW(v.inScatteringBatch(px, py, pz, vx, vy, vz, 1.5f, r, g, b), InvalidArgument);
    EXPECT_THROW(v.inScattering({0, 1, 2}, {0, 0, 1}, 1.0f), InvalidArgument);
    EXPECT_THROW(v.inScattering({0, 1, 2}, {0, 0, 0}, 0.5f), InvalidArgument);
    const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(f);
    nimbus_volume* c = nimbus_volume_load_memory(bytes.data(), bytes.size(), "fog");
    ASSERT_NE(c, nullptr);
    std::vector<float> cr(count), cg(count), cb(count);
    EXPECT_EQ(nimbus_volume_in_scattering_batch(c, count, px.data(), py.data(), pz.data(), vx.data(), vy.data(), vz.data(), 0.7f, nullptr,
                                                cr.data(), cg.data(), cb.data()),
              0);
    EXPECT_EQ(cr, r);
    EXPECT_EQ(cb, b);
    EXPECT_NE(nimbus_volume_in_scattering_batch(c, count, px.data(), py.data(), pz.data(), vx.data(), vy.data(), vz.data(), -1.0f, nullptr,
                                                cr.data(), cg.data(), cb.data()),
              0);
    EXPECT_NE(std::string(nimbus_last_error()).find("g: expected -1 < g < 1"), std::string::npos);
    vz[3] = vy[3] = vx[3] = 0.0f;
    EXPECT_NE(nimbus_volume_in_scattering_batch(c, count, px.data(), py.data(), pz.data(), vx.data(), vy.data(), vz.data(), 0.5f, nullptr,
                                                cr.data(), cg.data(), cb.data()),
              0);
    EXPECT_NE(std::string(nimbus_last_error()).find("view direction 3"), std::string::npos);
    nimbus_volume_free(c);
}

// The froxel integration (runtime/froxels.h) against its closed form: a homogeneous medium of
// extinction σ and constant σ_s S adds σ_s S (1 − e^{−σd})/σ by distance d with transmittance
// e^{−σd}, for any slicing, exact per slice; at σ = 0 it adds σ_s S d, and at σ = 10⁴ per metre
// it saturates at σ_s S / σ without overflow. kIntegration = 2e-5 relative: float products of
// up to 64 slices (measured below 4e-6).
TEST(Fog, FroxelIntegrationClosedForms) {
    constexpr double kIntegration = 2e-5;
    runtime::FroxelGrid grid;
    grid.width = 3;
    grid.height = 2;
    grid.depth = 64;
    grid.nearDistance = 0.25f;
    grid.farDistance = 80.0f;
    EXPECT_EQ(grid.sliceDistance(0), 0.0f);
    EXPECT_NEAR(grid.sliceDistance(1), 0.25, 1e-7);
    EXPECT_NEAR(grid.sliceDistance(64), 80.0, 1e-4);
    const std::size_t n = grid.froxelCount();
    const glm::dvec3 source(2.0, 1.0, 0.5);
    for (const double sigma : {0.0, 1e-3, 0.05, 1.0, 1e4}) {
        const std::vector<glm::vec3> scattering(n, glm::vec3(source));
        const std::vector<float> extinction(n, float(sigma));
        std::vector<glm::vec4> out(n);
        runtime::integrateFroxels(grid, scattering, extinction, out);
        for (int k = 0; k < grid.depth; ++k) {
            const double d = grid.sliceDistance(k + 1);
            const double path = sigma > 0.0 ? -std::expm1(-sigma * d) / sigma : d;
            for (int c = 0; c < 3; ++c) {
                const double want = source[c] * path;
                EXPECT_NEAR(out[grid.index(2, 1, k)][c], want, kIntegration * want) << sigma << " slice " << k;
            }
            EXPECT_NEAR(out[grid.index(0, 1, k)].w, std::exp(-sigma * d), kIntegration * std::exp(-sigma * d) + 1e-30) << sigma << " slice " << k;
        }
        // The lookup: the eye, a slice's far side, halfway through the first slice, beyond far.
        const std::span<const glm::vec4> f(out);
        EXPECT_EQ(runtime::lookupFroxels(grid, f, 0.5f, 0.5f, 0.0f), glm::vec4(0, 0, 0, 1));
        EXPECT_EQ(runtime::lookupFroxels(grid, f, 0.5f / 3.0f, 0.25f, grid.sliceDistance(10)), out[grid.index(0, 0, 9)]);
        EXPECT_NEAR(runtime::lookupFroxels(grid, f, 0.5f, 0.5f, 0.125f).x, 0.5 * double(out[grid.index(1, 0, 0)].x), 1e-6 * source.x);
        EXPECT_EQ(runtime::lookupFroxels(grid, f, 0.9f, 0.9f, 1e6f), out[grid.index(2, 1, 63)]);
    }
    // A slice of fog between clear air: only it adds light, dimmed by nothing in front of it and
    // dimming nothing but what lies behind it.
    std::vector<glm::vec3> scattering(n, glm::vec3(0.0f));
    std::vector<float> extinction(n, 0.0f);
    for (std::size_t c = 0; c < 6; ++c) {
        scattering[grid.index(0, 0, 20) + c] = glm::vec3(source);
        extinction[grid.index(0, 0, 20) + c] = 0.5f;
    }
    std::vector<glm::vec4> out(n);
    runtime::integrateFroxels(grid, scattering, extinction, out);
    const double length = double(grid.sliceDistance(21) - grid.sliceDistance(20));
    EXPECT_EQ(out[grid.index(1, 1, 19)], glm::vec4(0, 0, 0, 1));
    EXPECT_NEAR(out[grid.index(1, 1, 63)].x, source.x * -std::expm1(-0.5 * length) / 0.5, kIntegration * source.x);
    EXPECT_NEAR(out[grid.index(1, 1, 63)].w, std::exp(-0.5 * length), kIntegration);
    // Bad grids and spans are named.
    runtime::FroxelGrid bad = grid;
    bad.nearDistance = 0.0f;
    EXPECT_THROW(runtime::integrateFroxels(bad, scattering, extinction, out), InvalidArgument);
    bad = grid;
    bad.depth = 0;
    EXPECT_THROW(runtime::validateFroxelGrid(bad), InvalidArgument);
    EXPECT_THROW(runtime::integrateFroxels(grid, std::span<const glm::vec3>(scattering).first(5), extinction, out), InvalidArgument);
}

// Each runtime light's term scaled by its transmittance (the fog's own shadow): all ones give
// inScatteringBatch() itself, all zeros the baked SH alone (Layer::Baked), and one light at a
// time dimmed by t changes the result by (t − 1) times that light's share, which is what the
// difference of the two full answers with that light alone dimmed gives. kRounding as above.
TEST(Fog, LightTransmittanceScalesEachRuntimeLight) {
    constexpr double kRounding = 1e-4;
    lattice::ProbeField f = test::syntheticField(3, {5, 4, 4}, 31);
    test::addRuntimeLights(f, 31);
    const std::size_t lights = f.runtimeLights.size();
    ASSERT_GE(lights, 2u);
    const runtime::ProbeVolume v(std::move(f));
    SplitMix64 rng(8);
    const std::size_t count = 29;
    std::vector<float> px(count), py(count), pz(count), vx(count), vy(count), vz(count);
    for (std::size_t i = 0; i < count; ++i) {
        const glm::vec3 p = insidePoint(rng, {5, 4, 4}), d = randomDirection(rng);
        px[i] = p.x, py[i] = p.y, pz[i] = p.z, vx[i] = d.x, vy[i] = d.y, vz[i] = d.z;
    }
    const auto run = [&](const std::vector<float>* t, runtime::Layer layer) {
        std::vector<float> r(count), g(count), b(count);
        runtime::SampleOptions o;
        o.layer = layer;
        if (t) v.inScatteringBatch(px, py, pz, vx, vy, vz, 0.4f, r, g, b, *t, o);
        else v.inScatteringBatch(px, py, pz, vx, vy, vz, 0.4f, r, g, b, o);
        return r;
    };
    const std::vector<float> plain = run(nullptr, runtime::Layer::Total), baked = run(nullptr, runtime::Layer::Baked);
    const std::vector<float> ones(lights * count, 1.0f), zeros(lights * count, 0.0f);
    const std::vector<float> withOnes = run(&ones, runtime::Layer::Total), withZeros = run(&zeros, runtime::Layer::Total);
    std::vector<float> firstDimmed = ones;
    for (std::size_t i = 0; i < count; ++i) firstDimmed[i] = 0.25f; // light 0 at a quarter
    std::vector<float> firstOff = ones;
    for (std::size_t i = 0; i < count; ++i) firstOff[i] = 0.0f;
    const std::vector<float> dimmed = run(&firstDimmed, runtime::Layer::Total), off = run(&firstOff, runtime::Layer::Total);
    double lightShare = 0.0;
    for (std::size_t i = 0; i < count; ++i) {
        const double tol = kRounding * std::max(1.0, double(std::abs(plain[i])));
        EXPECT_NEAR(withOnes[i], plain[i], tol) << i;
        EXPECT_NEAR(withZeros[i], baked[i], tol) << i;
        EXPECT_NEAR(dimmed[i], double(off[i]) + 0.25 * double(plain[i] - off[i]), tol) << i;
        lightShare += double(plain[i] - off[i]);
    }
    EXPECT_GT(lightShare, 0.0) << "light 0 must light some of the points, or the test checks nothing";
    EXPECT_THROW(v.inScatteringBatch(px, py, pz, vx, vy, vz, 0.4f, std::span<float>(firstOff), std::span<float>(firstOff), std::span<float>(firstOff),
                                     std::span<const float>(ones).first(count)),
                 InvalidArgument);
}
