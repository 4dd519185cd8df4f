// bench_bake: the probe bake's throughput against raw Embree on the same rays, time per
// radiosity pass, and (with --table) the speed-versus-error table of docs/benchmarks.md.
//   BM_RawEmbree/R/scene   rtcIntersect1M over the cube-map rays of the bake's probes
//   BM_Pass0/R/scene       a bake with no bounce: capture + validity + projection per probe
//   BM_Bake/R/scene        a bake with 3 bounces: counters give seconds per pass (pass 0, the first
//                          bounce, the later ones) and later / pass 0
// Scenes: 0 the Cornell box, 1 the bundled level (needs Debian's assimp-testmodels).
// Run:   build/bin/bench_bake --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
// Table: build/bin/bench_bake --table
#include "bench_main.h"
#include "bench_scenes.h"

#include <nimbus/bake/bake.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/sh/cubemap.h>

#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <stdexcept>

using namespace nimbus;

namespace {

// Probe spacing per bundled scene: 7 cm in the Cornell box, 1.5 m in the level.
double spacingOf(int which) { return which == 0 ? 0.07 : 1.5; }

bake::BakeOptions options(int which, int res, int bounces) {
    bake::BakeOptions o;
    o.spacing = spacingOf(which);
    o.cubeRes = res;
    o.bounces = bounces;
    o.tolerance = 0.0;
    o.errorPoints = 0;
    return o;
}

#define NIMBUS_FIXTURE(state)                                                         \
    const bench::BundledScene* fxp = bench::sceneOf(state);                             \
    if (!fxp) return;                                                                   \
    const bench::BundledScene& fx = *fxp;                                               \
    const int which = int(state.range(1))

void BM_RawEmbree(benchmark::State& state) {
    NIMBUS_FIXTURE(state);
    const int r = int(state.range(0));
    // The probe positions of a bake at this spacing.
    bake::BakeReport rep;
    const lattice::ProbeField field = bake::bake(*fx.tracer, options(which, 2, 0), rep);
    std::vector<glm::vec3> points;
    for (std::size_t i = 0; i < field.probeCapacity(); ++i)
        if (field.inLattice(i)) points.emplace_back(field.layout.position(field.probeCoord(i)));
    std::vector<glm::vec3> dirs;
    for (int f = 0; f < 6; ++f)
        for (int j = 0; j < r; ++j)
            for (int i = 0; i < r; ++i) dirs.emplace_back(sh::cubeTexelDirection(sh::CubeFace(f), i, j, r));
    auto* scene = static_cast<RTCScene>(fx.tracer->embreeScene());
    std::int64_t rays = 0;
    for (auto _ : state) {
        tbb::parallel_for(std::size_t(0), points.size(), [&](std::size_t p) {
            thread_local std::vector<RTCRayHit> buf;
            buf.resize(dirs.size());
            for (std::size_t k = 0; k < dirs.size(); ++k) {
                RTCRayHit& rh = buf[k];
                std::memset(&rh, 0, sizeof rh);
                rh.ray.org_x = points[p].x, rh.ray.org_y = points[p].y, rh.ray.org_z = points[p].z;
                rh.ray.dir_x = dirs[k].x, rh.ray.dir_y = dirs[k].y, rh.ray.dir_z = dirs[k].z;
                rh.ray.tfar = std::numeric_limits<float>::infinity();
                rh.ray.mask = 0xffffffffu;
                rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            }
            RTCIntersectContext ctx;
            rtcInitIntersectContext(&ctx);
            ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
            rtcIntersect1M(scene, &ctx, buf.data(), unsigned(buf.size()), sizeof(RTCRayHit));
            benchmark::DoNotOptimize(buf.data());
        });
        rays += std::int64_t(points.size() * dirs.size());
    }
    state.counters["rays/s"] = benchmark::Counter(double(rays), benchmark::Counter::kIsRate);
    state.counters["probes/s"] = benchmark::Counter(double(rays) / double(dirs.size()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RawEmbree)->ArgsProduct({{8, 16, 32}, {0, 1}})->ArgNames({"R", "scene"})->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Pass0(benchmark::State& state) {
    NIMBUS_FIXTURE(state);
    const bake::BakeOptions o = options(which, int(state.range(0)), 0);
    std::int64_t rays = 0, probes = 0;
    for (auto _ : state) {
        bake::BakeReport rep;
        const lattice::ProbeField f = bake::bake(*fx.tracer, o, rep);
        benchmark::DoNotOptimize(f.sh.data());
        rays += std::int64_t(rep.rays);
        probes += std::int64_t(rep.probes);
    }
    state.counters["rays/s"] = benchmark::Counter(double(rays), benchmark::Counter::kIsRate);
    state.counters["probes/s"] = benchmark::Counter(double(probes), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Pass0)->ArgsProduct({{8, 16, 32}, {0, 1}})->ArgNames({"R", "scene"})->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Bake(benchmark::State& state) {
    NIMBUS_FIXTURE(state);
    const bake::BakeOptions o = options(which, int(state.range(0)), 3);
    double pass0 = 0.0, radiosity = 0.0, first = 0.0, later = 0.0;
    int n = 0;
    for (auto _ : state) {
        bake::BakeReport rep;
        const lattice::ProbeField f = bake::bake(*fx.tracer, o, rep);
        benchmark::DoNotOptimize(f.sh.data());
        pass0 += rep.passes[0].seconds;
        for (std::size_t p = 1; p < rep.passes.size(); ++p) radiosity += rep.passes[p].seconds / double(rep.passes.size() - 1);
        first += rep.passes[1].seconds;
        if (rep.passes.size() < 3) throw std::runtime_error("BM_Bake: expected 3 bounces, the bake converged earlier");
        for (std::size_t p = 2; p < rep.passes.size(); ++p) later += rep.passes[p].seconds / double(rep.passes.size() - 2);
        ++n;
    }
    state.counters["pass0_ms"] = 1e3 * pass0 / n;
    state.counters["radiosity_pass_ms"] = 1e3 * radiosity / n; // every bounce pass
    state.counters["first_bounce_ms"] = 1e3 * first / n;       // pass 1: records the hit replay
    state.counters["later_pass_ms"] = 1e3 * later / n;         // passes 2, 3: replay it
    state.counters["later_over_pass0"] = later / pass0;
}
BENCHMARK(BM_Bake)->ArgsProduct({{8, 16}, {0, 1}})->ArgNames({"R", "scene"})->Unit(benchmark::kMillisecond)->UseRealTime();

// The speed-versus-error table: cube resolution × order × spacing × passes → bake time and
// irradiance error at fixed random points against the reference.
void table() {
    for (int which : {0, 1}) {
        const bench::BundledScene* f = bench::bundledScene(which);
        if (!f) {
            std::printf("%s: skipped (Debian's assimp-testmodels is not installed)\n", which ? "level" : "cornell");
            continue;
        }
        // Fixed points from a reference-quality field's lattice.
        bake::BakeReport rep;
        const lattice::ProbeField base = bake::bake(*f->tracer, options(which, 8, 0), rep);
        const bake::ErrorPoints pts = bake::makeErrorPoints(*f->tracer, base, 32, 2048, 7);
        std::printf("\n%s (%zu error points, 2048 reference samples each)\n", which ? "level (FZK-Haus)" : "Cornell box", pts.points.size());
        std::printf("| cube | order | spacing [m] | bounces | probes | time [s] | mean error | p95 error |\n|---|---|---|---|---|---|---|---|\n");
        for (int res : {8, 16})
            for (int order : {2, 3, 5}) // order 4 adds only band 3, whose irradiance factor is 0
                for (double scale : {1.0, 0.5})
                    for (int bounces : {1, 4}) {
                        bake::BakeOptions o = options(which, res, bounces);
                        o.order = order;
                        o.spacing = spacingOf(which) * scale;
                        const auto t0 = std::chrono::steady_clock::now();
                        bake::BakeReport r;
                        const lattice::ProbeField field = bake::bake(*f->tracer, o, r);
                        const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                        const bake::ErrorEstimate e = bake::estimateError(field, pts, {false, false});
                        std::printf("| %d | %d | %.3f | %d | %zu | %.2f | %.1f%% | %.1f%% |\n", res, order, o.spacing, bounces, r.probes, secs,
                                    100 * e.mean, 100 * e.p95);
                        std::fflush(stdout);
                    }
    }
}

} // namespace

int main(int argc, char** argv) { return nimbus::bench::benchMain(argc, argv, "--table", table); }
