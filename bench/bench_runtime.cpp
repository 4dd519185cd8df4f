// bench_runtime: the runtime's batch irradiance (the per-frame hot path) against, in the same
// run:
//   * the straightforward scalar implementation (ProbeVolume::irradianceScalar: interpolate
//     the radiance SH point by point, then convolve and evaluate);
//   * the kernel's general path alone (ProbeVolume::irradianceBatchGeneral: the kernel
//     without its plain-sampling specialisations, as it was before them);
//   * this core's measured memory bandwidth (a streaming read) and FMA peak (independent
//     8-lane FMA chains), turned into samples/s limits with the kernel's bytes and FLOPs per
//     sample (counters bw_limit and flop_limit, in samples/s);
// for SH orders 2 (L1) and 3 (L2), with and without gradients, for coherent batches (a
// 128×128 raster over a wall, row by row, as a shader would ask) and random ones (uniform
// points and normals in the lattice), on one core; and the cost of light layers (runtime
// lights) against the same field without them, and of finer levels (the page-table lookup and
// the per-level sort) against the single-level field; and fog in-scattering over a froxel grid
// (BM_FogInScattering, with lights dimmed by a volumetric shadow as lights = 2) against the
// batch irradiance and the bandwidth limit, and the froxel grid's integration
// (BM_FroxelIntegrate) against the bandwidth limit.
// Run: build/bin/bench_runtime --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include "machine_limits.h"
#include "probe_builders.h"

#include <nimbus/core/random.h>
#include <nimbus/runtime/froxels.h>
#include <nimbus/runtime/probe_volume.h>

#include <benchmark/benchmark.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

using namespace nimbus;

namespace {

// A level-sized field: 40 × 12 × 40 probes at 0.4 m (16 m × 4.4 m × 16 m), nearly all valid.
const runtime::ProbeVolume& volume(int order) {
    static const runtime::ProbeVolume v2(test::syntheticField(2, {40, 12, 40}, 2, {0.02, 0.03, 0.0}));
    static const runtime::ProbeVolume v3(test::syntheticField(3, {40, 12, 40}, 3, {0.02, 0.03, 0.0}));
    return order == 2 ? v2 : v3;
}

struct Batch {
    std::vector<float> in[6], out[3];
};

// Coherent (kind 1, 2): a 128 × 128 raster over a wall (z = const) seen by a camera, row by
// row, normals facing it with a slight per-pixel wobble (a normal-mapped surface); kind 1
// spans 1.5 m × 1.5 m (34 pixels per lattice cell along a row, as a screen-space pass sees a
// nearby wall), kind 2 spans 6 m × 3 m (8.5 pixels per cell: a low-resolution buffer or the
// vertices of an object). Random (kind 0): uniform points and normals in the lattice.
Batch makeBatch(const runtime::ProbeVolume& v, int kind) {
    const bool coherent = kind != 0;
    const float width = kind == 1 ? 1.5f : 6.0f, height = kind == 1 ? 1.5f : 3.0f;
    const std::size_t side = 128, n = side * side;
    Batch b;
    for (auto& a : b.in) a.resize(n);
    for (auto& a : b.out) a.resize(n);
    const glm::vec3 lo(v.field().layout.origin);
    const glm::vec3 ext = float(v.field().layout.spacing) * glm::vec3(v.field().layout.dims - 1);
    SplitMix64 rng(7);
    for (std::size_t i = 0; i < n; ++i) {
        glm::vec3 p, nrm;
        if (coherent) {
            p = lo + glm::vec3(2.0f + width * float(i % side) / float(side), 0.5f + height * float(i / side) / float(side), 0.5f * ext.z);
            nrm = glm::normalize(glm::vec3(0.2f * float(rng.uniform() - 0.5), 0.2f * float(rng.uniform() - 0.5), 1.0f));
        } else {
            p = lo + ext * glm::vec3(float(rng.uniform()), float(rng.uniform()), float(rng.uniform()));
            const double z = 1 - 2 * rng.uniform(), phi = 2 * std::numbers::pi * rng.uniform();
            nrm = glm::vec3(glm::dvec3(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z));
        }
        for (int a = 0; a < 3; ++a) {
            b.in[a][i] = p[a];
            b.in[3 + a][i] = nrm[a];
        }
    }
    return b;
}

// FLOPs per sample of the kernel's useful arithmetic: per corner and RGB coefficient one FMA
// (with gradients four), then the basis dot product.
double flopsPerSample(int order, bool gradients) {
    const double n = order * order;
    return 2.0 * 8 * 3 * n * (gradients ? 4 : 1) + 2.0 * 3 * n;
}

// Streamed bytes per sample: six input and three output floats.
constexpr double kBytesPerSample = 9 * sizeof(float);

BENCHMARK(bench::BM_MemoryBandwidth)->Unit(benchmark::kMillisecond);
BENCHMARK(bench::BM_FmaPeak)->Unit(benchmark::kMillisecond);
BENCHMARK(bench::BM_FmaPeak512)->Unit(benchmark::kMillisecond);

// Args: order, gradients, batch kind (0 random, 1 coherent screen-like, 2 coherent coarse),
// leak-aware; `general`: the kernel's general path alone (BM_BatchGeneral); `lanes`: the
// kernel's block width (runtime::setBatchLanes: 0 the widest the CPU runs, 8 the 8-lane one).
void runBatch(benchmark::State& state, bool general, int lanes = 0) {
    const int order = int(state.range(0));
    const runtime::SampleOptions o{state.range(1) != 0, state.range(3) != 0};
    const runtime::ProbeVolume& v = volume(order);
    Batch b = makeBatch(v, int(state.range(2)));
    runtime::setBatchLanes(lanes);
    // Leak-aware sampling keeps 8-lane blocks (docs/runtime.md, "The batch kernel").
    const int width = o.leakAware ? std::min(8, runtime::batchLanes()) : runtime::batchLanes();
    state.counters["lanes"] = width;
    for (auto _ : state) {
        if (general)
            v.irradianceBatchGeneral(b.in[0], b.in[1], b.in[2], b.in[3], b.in[4], b.in[5], b.out[0], b.out[1], b.out[2], o);
        else
            v.irradianceBatch(b.in[0], b.in[1], b.in[2], b.in[3], b.in[4], b.in[5], b.out[0], b.out[1], b.out[2], o);
        benchmark::DoNotOptimize(b.out[0].data());
    }
    state.SetItemsProcessed(state.iterations() * std::int64_t(b.in[0].size()));
    // The FMA peak at the kernel's width: 16-lane blocks run 512-bit FMAs.
    state.counters["flop_limit"] = (width == 16 ? bench::flopPeak512() : bench::flopPeak()) / flopsPerSample(order, o.gradients);
    state.counters["bw_limit"] = bench::bandwidth() / kBytesPerSample;
    runtime::setBatchLanes(0);
}
void BM_Batch(benchmark::State& state) { runBatch(state, false); }
BENCHMARK(BM_Batch)
    ->ArgNames({"order", "grad", "batch", "leak"})
    ->Args({2, 0, 1, 0})->Args({2, 1, 1, 0})->Args({2, 0, 2, 0})->Args({2, 1, 2, 0})->Args({2, 0, 0, 0})->Args({2, 1, 0, 0})
    ->Args({3, 0, 1, 0})->Args({3, 1, 1, 0})->Args({3, 0, 2, 0})->Args({3, 1, 2, 0})->Args({3, 0, 0, 0})->Args({3, 1, 0, 0})
    ->Args({3, 0, 1, 1})->Args({3, 1, 1, 1})
    ->Unit(benchmark::kMicrosecond);

// The same batches on the kernel's general path alone (irradianceBatchGeneral: the kernel as
// it was before its plain-sampling specialisations, and what leak-aware and light-layer
// sampling still run): the baseline of BM_Batch in the same run.
// The same kernel in 8-lane blocks (runtime::setBatchLanes(8): the width of every machine
// without AVX-512, and the kernel's only one before Note [Wide blocks]): the baseline of the
// 16-lane blocks in the same run.
void BM_Batch8(benchmark::State& state) { runBatch(state, false, 8); }
BENCHMARK(BM_Batch8)
    ->ArgNames({"order", "grad", "batch", "leak"})
    ->Args({2, 0, 1, 0})->Args({2, 1, 1, 0})->Args({3, 0, 1, 0})->Args({3, 1, 1, 0})->Args({3, 0, 2, 0})->Args({3, 1, 2, 0})
    ->Args({3, 0, 0, 0})->Args({3, 1, 0, 0})->Args({3, 0, 1, 1})->Args({3, 1, 1, 1})
    ->Unit(benchmark::kMicrosecond);

void BM_BatchGeneral(benchmark::State& state) { runBatch(state, true); }
BENCHMARK(BM_BatchGeneral)
    ->ArgNames({"order", "grad", "batch", "leak"})
    ->Args({2, 0, 1, 0})->Args({2, 1, 1, 0})->Args({3, 0, 1, 0})->Args({3, 1, 1, 0})->Args({3, 0, 2, 0})->Args({3, 1, 2, 0})
    ->Args({3, 0, 0, 0})->Args({3, 1, 0, 0})
    ->Unit(benchmark::kMicrosecond);

void BM_Scalar(benchmark::State& state) {
    const int order = int(state.range(0));
    const runtime::SampleOptions o{state.range(1) != 0, state.range(3) != 0};
    const runtime::ProbeVolume& v = volume(order);
    Batch b = makeBatch(v, int(state.range(2)));
    const std::size_t n = b.in[0].size();
    for (auto _ : state) {
        for (std::size_t i = 0; i < n; ++i) {
            const glm::vec3 e = v.irradianceScalar({b.in[0][i], b.in[1][i], b.in[2][i]}, {b.in[3][i], b.in[4][i], b.in[5][i]}, o);
            b.out[0][i] = e.x;
            b.out[1][i] = e.y;
            b.out[2][i] = e.z;
        }
        benchmark::DoNotOptimize(b.out[0].data());
    }
    state.SetItemsProcessed(state.iterations() * std::int64_t(n));
}
BENCHMARK(BM_Scalar)
    ->ArgNames({"order", "grad", "batch", "leak"})
    ->Args({2, 0, 1, 0})->Args({2, 1, 1, 0})->Args({3, 0, 1, 0})->Args({3, 1, 1, 0})->Args({3, 0, 2, 0})->Args({3, 0, 0, 0})
    ->Args({3, 0, 1, 1})
    ->Unit(benchmark::kMicrosecond);

// Light layers: the order-3 field with three runtime lights, Layer::Total, against the same
// field without them in the same run (lights = 0): what evaluating runtime lights at every
// point costs the batch. lights = 1: the delta lights of test::addRuntimeLights (a lamp, a
// spot, a sun); lights = 2: the area lights of test::addAreaRuntimeLights (a sphere, a rect,
// a two-sided rect), whose closed forms run lane by lane; lights = 3: the delta lights with
// shadow-edge distances (version 7 files: the visibility from the blended distance).
// Args: lights (0 to 3), batch kind, gradients, leak-aware (the runtime's default sampling,
// whose runtime lights blend with weights of their own: Note [Light weights]).
void BM_LightLayers(benchmark::State& state) {
    static const runtime::ProbeVolume withLights = [] {
        lattice::ProbeField f = test::syntheticField(3, {40, 12, 40}, 3, {0.02, 0.03, 0.0});
        test::addRuntimeLights(f, 3);
        return runtime::ProbeVolume(std::move(f));
    }();
    static const runtime::ProbeVolume withAreaLights = [] {
        lattice::ProbeField f = test::syntheticField(3, {40, 12, 40}, 3, {0.02, 0.03, 0.0});
        test::addAreaRuntimeLights(f);
        return runtime::ProbeVolume(std::move(f));
    }();
    static const runtime::ProbeVolume withEdges = [] {
        lattice::ProbeField f = test::syntheticField(3, {40, 12, 40}, 3, {0.02, 0.03, 0.0});
        test::addRuntimeLights(f, 3);
        test::addEdgeDistances(f, 4);
        return runtime::ProbeVolume(std::move(f));
    }();
    const runtime::ProbeVolume& v = state.range(0) == 0 ? volume(3) : state.range(0) == 1 ? withLights : state.range(0) == 2 ? withAreaLights : withEdges;
    const runtime::SampleOptions o{state.range(2) != 0, state.range(3) != 0};
    Batch b = makeBatch(v, int(state.range(1)));
    for (auto _ : state) {
        v.irradianceBatch(b.in[0], b.in[1], b.in[2], b.in[3], b.in[4], b.in[5], b.out[0], b.out[1], b.out[2], o);
        benchmark::DoNotOptimize(b.out[0].data());
    }
    state.SetItemsProcessed(state.iterations() * std::int64_t(b.in[0].size()));
}
BENCHMARK(BM_LightLayers)
    ->ArgNames({"lights", "batch", "grad", "leak"})
    ->Args({0, 1, 0, 0})->Args({1, 1, 0, 0})->Args({3, 1, 0, 0})->Args({2, 1, 0, 0})->Args({0, 0, 0, 0})->Args({1, 0, 0, 0})->Args({3, 0, 0, 0})->Args({2, 0, 0, 0})
    ->Args({0, 1, 1, 0})->Args({1, 1, 1, 0})
    ->Args({0, 1, 0, 1})->Args({1, 1, 0, 1})->Args({3, 1, 0, 1})
    ->Unit(benchmark::kMicrosecond);

// Fog (ProbeVolume::inScatteringBatch): a froxel grid of 160 × 90 × 64 (921,600 froxels, the
// common 1920×1080 / 12 px tiles, 64 slices exponentially from 0.5 to 14 m) seen from inside
// the field, each froxel's centre and its view ray's direction, g = 0.85; against the batch
// irradiance of the same field in the same run (BM_Batch) and the bandwidth limit of
// streaming its six inputs and three outputs (bw_limit, froxels/s). Args: order, lights (0:
// none; 1: the lamp, spot and sun of test::addRuntimeLights, Layer::Total; 2: the same, each
// times a transmittance per froxel, the inScatteringBatch overload for a fog's own shadow).
void BM_FogInScattering(benchmark::State& state) {
    static const runtime::ProbeVolume withLights = [] {
        lattice::ProbeField f = test::syntheticField(3, {40, 12, 40}, 3, {0.02, 0.03, 0.0});
        test::addRuntimeLights(f, 3);
        return runtime::ProbeVolume(std::move(f));
    }();
    const runtime::ProbeVolume& v = state.range(1) != 0 ? withLights : volume(int(state.range(0)));
    const glm::vec3 lo(v.field().layout.origin);
    const glm::vec3 ext = float(v.field().layout.spacing) * glm::vec3(v.field().layout.dims - 1);
    const glm::vec3 eye = lo + glm::vec3(0.5f * ext.x, 0.4f * ext.y, 0.5f);
    const int tx = 160, ty = 90, tz = 64;
    const std::size_t n = std::size_t(tx) * ty * tz;
    Batch b;
    for (auto& a : b.in) a.resize(n);
    for (auto& a : b.out) a.resize(n);
    const float tanHalf = std::tan(0.5f * 60.0f * float(std::numbers::pi) / 180.0f), aspect = 16.0f / 9.0f;
    std::size_t i = 0;
    for (int z = 0; z < tz; ++z) {
        const float depth = 0.5f * std::pow(28.0f, (float(z) + 0.5f) / float(tz)); // 0.5 … 14 m
        for (int y = 0; y < ty; ++y)
            for (int x = 0; x < tx; ++x, ++i) {
                const glm::vec3 d = glm::normalize(glm::vec3((2.0f * (float(x) + 0.5f) / float(tx) - 1.0f) * tanHalf * aspect,
                                                             (1.0f - 2.0f * (float(y) + 0.5f) / float(ty)) * tanHalf, 1.0f));
                const glm::vec3 p = eye + depth * d;
                for (int a = 0; a < 3; ++a) {
                    b.in[a][i] = p[a];
                    b.in[3 + a][i] = d[a];
                }
            }
    }
    // lights = 2: the same lights, each dimmed by a transmittance per froxel (a volumetric shadow).
    const std::vector<float> transmittance(state.range(1) == 2 ? v.runtimeLights().size() * n : 0, 0.7f);
    for (auto _ : state) {
        if (state.range(1) == 2)
            v.inScatteringBatch(b.in[0], b.in[1], b.in[2], b.in[3], b.in[4], b.in[5], 0.85f, b.out[0], b.out[1], b.out[2], transmittance);
        else v.inScatteringBatch(b.in[0], b.in[1], b.in[2], b.in[3], b.in[4], b.in[5], 0.85f, b.out[0], b.out[1], b.out[2]);
        benchmark::DoNotOptimize(b.out[0].data());
    }
    state.SetItemsProcessed(state.iterations() * std::int64_t(n));
    state.counters["bw_limit"] = bench::bandwidth() / kBytesPerSample;
}
BENCHMARK(BM_FogInScattering)->ArgNames({"order", "lights"})->Args({2, 0})->Args({3, 0})->Args({3, 1})->Args({3, 2})->Unit(benchmark::kMillisecond);

// The froxel grid's front-to-back integration (runtime::integrateFroxels) over the same
// 160 × 90 × 64 grid, against streaming its 16 bytes in and 16 out per froxel (bw_limit).
void BM_FroxelIntegrate(benchmark::State& state) {
    runtime::FroxelGrid grid; // 160 × 90 × 64
    grid.farDistance = 14.0f;
    const std::size_t n = grid.froxelCount();
    SplitMix64 rng(4);
    std::vector<glm::vec3> scattering(n);
    std::vector<float> extinction(n);
    for (std::size_t i = 0; i < n; ++i) {
        scattering[i] = glm::vec3(float(rng.uniform()), float(rng.uniform()), float(rng.uniform()));
        extinction[i] = float(0.2 * rng.uniform());
    }
    std::vector<glm::vec4> out(n);
    for (auto _ : state) {
        runtime::integrateFroxels(grid, scattering, extinction, out);
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(state.iterations() * std::int64_t(n));
    state.counters["bw_limit"] = bench::bandwidth() / 32.0;
}
BENCHMARK(BM_FroxelIntegrate)->Unit(benchmark::kMillisecond);

// Finer levels: the order-3 field with `levels` finer levels refined over a slab that the
// coherent rasters cross (x < 4 m and |z − the raster's plane| < 1 m: about half of the
// screen-like raster, a third of the coarse one), against the same field without levels in
// the same run (levels = 0). What the page-table lookup per level and the sort by level cost.
const runtime::ProbeVolume& levelVolume(int levels) {
    static const auto make = [](int count) {
        lattice::ProbeField f = test::syntheticField(3, {40, 12, 40}, 3, {0.02, 0.03, 0.0});
        const double zMid = 0.5 * f.layout.spacing * double(f.layout.dims.z - 1);
        SplitMix64 rng(11);
        for (int k = 1; k <= count; ++k) {
            lattice::ProbeField l;
            l.order = f.order;
            l.hasDistances = true;
            l.layout = f.levelLayout(k);
            const double h = l.layout.spacing;
            const glm::ivec3 lo(0, 0, int((zMid - 1.0) / h)), hi(int(4.0 / h), l.layout.dims.y - 1, int((zMid + 1.0) / h));
            std::vector<glm::ivec3> bricks;
            const glm::ivec3 bd = l.layout.brickDims();
            for (int z = 0; z < bd.z; ++z)
                for (int y = 0; y < bd.y; ++y)
                    for (int x = 0; x < bd.x; ++x)
                        if (x * lattice::kBrickSize <= hi.x && z * lattice::kBrickSize <= hi.z && (z + 1) * lattice::kBrickSize > lo.z)
                            bricks.emplace_back(x, y, z);
            l.allocate(bricks);
            for (std::size_t i = 0; i < l.probeCapacity(); ++i) {
                const glm::ivec3 q = l.probeCoord(i);
                if (!l.inLattice(i) || glm::any(glm::lessThan(q, lo)) || glm::any(glm::greaterThan(q, hi))) continue;
                l.flags[i] = lattice::kProbeValid;
                if (glm::all(glm::lessThan(q, hi))) l.flags[i] |= lattice::kProbeRefined;
                for (int c = 0; c < 27; ++c) l.shOf(i)[c] = float(2 * rng.uniform() - 1);
                for (int b = 0; b < lattice::kDistanceBins; ++b) {
                    const float mean = float(h * (0.5 + rng.uniform()));
                    l.distances[(i * lattice::kDistanceBins + std::size_t(b)) * 2] = mean;
                    l.distances[(i * lattice::kDistanceBins + std::size_t(b)) * 2 + 1] = 1.1f * mean * mean;
                }
            }
            f.levels.push_back(std::move(l));
        }
        return runtime::ProbeVolume(std::move(f));
    };
    static const runtime::ProbeVolume one = make(1), two = make(2);
    // levels = −1: one uniform lattice at level 1's spacing over the same box, the raster's
    // cells as dense as in level 1 (the lookup's cost is the difference from levels = 1).
    static const runtime::ProbeVolume fine = [] {
        lattice::ProbeField f = test::syntheticField(3, {79, 23, 79}, 5, {0.0, 0.0, 0.0});
        f.layout.spacing = 0.2;
        return runtime::ProbeVolume(std::move(f));
    }();
    return levels == 0 ? volume(3) : levels == 1 ? one : levels == 2 ? two : fine;
}

// Args: levels (0, 1, 2; −1 the uniform fine lattice), batch kind, leak-aware.
void BM_Levels(benchmark::State& state) {
    const runtime::ProbeVolume& v = levelVolume(int(state.range(0)));
    const runtime::SampleOptions o{false, state.range(2) != 0};
    Batch b = makeBatch(v, int(state.range(1)));
    for (auto _ : state) {
        v.irradianceBatch(b.in[0], b.in[1], b.in[2], b.in[3], b.in[4], b.in[5], b.out[0], b.out[1], b.out[2], o);
        benchmark::DoNotOptimize(b.out[0].data());
    }
    state.SetItemsProcessed(state.iterations() * std::int64_t(b.in[0].size()));
}
BENCHMARK(BM_Levels)
    ->ArgNames({"levels", "batch", "leak"})
    ->Args({0, 1, 0})->Args({-1, 1, 0})->Args({1, 1, 0})->Args({2, 1, 0})->Args({0, 2, 0})->Args({-1, 2, 0})->Args({1, 2, 0})->Args({2, 2, 0})
    ->Args({0, 1, 1})->Args({-1, 1, 1})->Args({1, 1, 1})->Args({0, 0, 0})->Args({1, 0, 0})
    ->Unit(benchmark::kMicrosecond);

} // namespace

BENCHMARK_MAIN();
