// bench_render: cube-map capture against bare Embree on the same rays, the projection, and
// BVH builds. Everything runs in one process so the figures in docs/benchmarks.md are ratios.
//   BM_EmbreeSingle/R     rtcIntersect1 over the 6R² cube rays of 16 probe points (baseline)
//   BM_EmbreeStream/R     rtcIntersect1M over the same rays (the other baseline)
//   BM_Capture/R          renderCubeMap: rays + hit records + emission shading + environment
//   BM_CaptureProbeSH/R   the full probe: capture + order-3 projection + analytic lights
//   BM_Build/<scene>      RayTracer construction (BVH build), Medium and High quality
// Scenes (scene:0 / scene:1 in the names): the bundled Cornell box and level (when Debian's assimp-testmodels is installed), the
// bunny and dragon of ../shared/data/meshes (when present).
// Run: build/bin/bench_render --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include "bench_scenes.h"

#include <nimbus/cubemap/capture.h>
#include <nimbus/scene/ray_tracer.h>

#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>

#include <filesystem>
#include <limits>
#include <memory>
#include <vector>

using namespace nimbus;

namespace {

// 16 probe points in each bundled scene (bench_scenes.h).
const std::vector<glm::dvec3>& pointsOf(int which) {
    static const std::vector<glm::dvec3> points[2] = {[] {
                                                          std::vector<glm::dvec3> p;
                                                          for (int i = 0; i < 16; ++i) p.emplace_back(0.05 + 0.03 * i, 0.05 + 0.028 * i, 0.04 + 0.031 * i);
                                                          return p;
                                                      }(),
                                                      [] {
                                                          std::vector<glm::dvec3> p;
                                                          for (int i = 0; i < 16; ++i) p.emplace_back(-1.0 + 1.0 * i, 0.3 + 0.35 * i, -11.0 + 0.8 * i);
                                                          return p;
                                                      }()};
    return points[which];
}

#define NIMBUS_FIXTURE(state)                                                                  \
    const bench::BundledScene* fxp = bench::sceneOf(state);                                    \
    if (!fxp) return;                                                                          \
    const bench::BundledScene& fx = *fxp;                                                      \
    const std::vector<glm::dvec3>& points = pointsOf(int(state.range(1)))

std::vector<RTCRayHit> cubeRays(const glm::dvec3& p, int r) {
    std::vector<RTCRayHit> rays;
    for (int f = 0; f < 6; ++f)
        for (int j = 0; j < r; ++j)
            for (int i = 0; i < r; ++i) {
                const glm::dvec3 d = sh::cubeTexelDirection(sh::CubeFace(f), i, j, r);
                RTCRayHit rh{};
                rh.ray.org_x = float(p.x), rh.ray.org_y = float(p.y), rh.ray.org_z = float(p.z);
                rh.ray.dir_x = float(d.x), rh.ray.dir_y = float(d.y), rh.ray.dir_z = float(d.z);
                rh.ray.tnear = 0.0f;
                rh.ray.tfar = std::numeric_limits<float>::infinity();
                rh.ray.mask = 0xffffffffu;
                rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
                rays.push_back(rh);
            }
    return rays;
}

// The raw-Embree baselines: the cube rays of every probe point, traced by `trace` (one
// context per point, as a capture does).
template <typename Trace>
void embreeBaseline(benchmark::State& state, Trace&& trace) {
    NIMBUS_FIXTURE(state);
    const int r = int(state.range(0));
    std::vector<std::vector<RTCRayHit>> all;
    for (const auto& p : points) all.push_back(cubeRays(p, r));
    auto* scene = static_cast<RTCScene>(fx.tracer->embreeScene());
    std::vector<RTCRayHit> work;
    std::int64_t rays = 0;
    for (auto _ : state) {
        for (const auto& set : all) {
            work = set;
            RTCIntersectContext ctx;
            rtcInitIntersectContext(&ctx);
            trace(scene, ctx, work);
            benchmark::DoNotOptimize(work.data());
            rays += std::int64_t(work.size());
        }
    }
    state.counters["rays/s"] = benchmark::Counter(double(rays), benchmark::Counter::kIsRate);
}

void BM_EmbreeSingle(benchmark::State& state) {
    embreeBaseline(state, [](RTCScene scene, RTCIntersectContext& ctx, std::vector<RTCRayHit>& work) {
        for (RTCRayHit& rh : work) rtcIntersect1(scene, &ctx, &rh);
    });
}
BENCHMARK(BM_EmbreeSingle)->ArgsProduct({{8, 16, 32}, {0, 1}})->ArgNames({"R", "scene"});

void BM_EmbreeStream(benchmark::State& state) {
    embreeBaseline(state, [](RTCScene scene, RTCIntersectContext& ctx, std::vector<RTCRayHit>& work) {
        ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
        rtcIntersect1M(scene, &ctx, work.data(), unsigned(work.size()), sizeof(RTCRayHit));
    });
}
BENCHMARK(BM_EmbreeStream)->ArgsProduct({{8, 16, 32}, {0, 1}})->ArgNames({"R", "scene"});

void BM_Capture(benchmark::State& state) {
    NIMBUS_FIXTURE(state);
    cubemap::CaptureOptions o;
    o.resolution = int(state.range(0));
    std::int64_t rays = 0;
    for (auto _ : state) {
        for (const auto& p : points) {
            const cubemap::Capture c = cubemap::renderCubeMap(*fx.tracer, p, o);
            benchmark::DoNotOptimize(c.red.data());
            rays += std::int64_t(c.rays);
        }
    }
    state.counters["rays/s"] = benchmark::Counter(double(rays), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Capture)->ArgsProduct({{8, 16, 32}, {0, 1}})->ArgNames({"R", "scene"});

void BM_CaptureProbeSH(benchmark::State& state) {
    NIMBUS_FIXTURE(state);
    cubemap::CaptureOptions o;
    o.resolution = int(state.range(0));
    const sh::CubeProjection table(3, o.resolution);
    std::int64_t probes = 0;
    for (auto _ : state) {
        for (const auto& p : points) {
            const sh::RadianceSH s = cubemap::probeRadianceSH(*fx.tracer, p, o, table);
            benchmark::DoNotOptimize(s[0]);
            ++probes;
        }
    }
    state.counters["probes/s"] = benchmark::Counter(double(probes), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_CaptureProbeSH)->ArgsProduct({{8, 16, 32}, {0, 1}})->ArgNames({"R", "scene"});

void buildBenchmark(benchmark::State& state, std::filesystem::path file, scene::BuildQuality quality) {
    if (!std::filesystem::exists(file)) {
        state.SkipWithError(("missing " + file.string()).c_str());
        return;
    }
    scene::Scene s;
    if (file.extension() == ".json") {
        s = scene::loadScene(file);
    } else {
        scene::ImportedMesh m = scene::importMesh(file, glm::dmat4(1.0));
        m.mesh.materials.assign(m.mesh.triangles.size(), 0);
        s.materials.resize(1);
        s.meshes.push_back(std::move(m.mesh));
    }
    scene::TracerOptions o;
    o.quality = quality;
    for (auto _ : state) {
        scene::RayTracer t(s, o);
        benchmark::DoNotOptimize(t.embreeScene());
    }
    state.counters["triangles"] = double(s.triangleCount());
}

} // namespace

int main(int argc, char** argv) {
    const std::filesystem::path shared = bench::kSource / ".." / "shared" / "data" / "meshes";
    const std::pair<const char*, std::filesystem::path> scenes[] = {
        {"cornell_box", bench::kSource / "scenes/cornell_box/cornell_box.json"},
        {"level_fzk_haus", bench::kSource / "scenes/level/level.json"},
        {"bunny", shared / "bunny00.off"},
        {"dragon", shared / "ChineseDragon-10kv.off"},
    };
    for (const auto& [name, path] : scenes) {
        if (!std::filesystem::exists(path)) continue;
        benchmark::RegisterBenchmark((std::string("BM_Build/") + name + "/medium").c_str(), buildBenchmark, path, scene::BuildQuality::Medium)
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark((std::string("BM_Build/") + name + "/high").c_str(), buildBenchmark, path, scene::BuildQuality::High)
            ->Unit(benchmark::kMillisecond);
    }
    benchmark::Initialize(&argc, argv);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
