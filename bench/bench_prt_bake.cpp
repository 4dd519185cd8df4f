// bench_prt_bake: the precompute of a PRT object (prt::computeTransfer) against raw Embree on
// the same number of rays, measured in the same run.
//   BM_RawOccluded/mesh     rtcOccluded1M: every vertex's hemisphere of directions (1,024, as
//                           `nimbus prt bake` casts), from the vertex, against the object
//   BM_RawIntersect/mesh    the same rays with rtcIntersect1M (the interreflection's closest hits)
//   BM_Precompute/mesh/kind/order   computeTransfer: kind 0 unshadowed (no rays), 1 shadowed,
//                           2 interreflected (to its tolerance); order 3, 4 or 6
// Counters: rays/s (vertices × directions a second, so the precompute's figure compares with
// the raw ones directly), vertices/s. Meshes: 0 the Stanford bunny (37,706 vertices), 1 the
// Chinese dragon (10,000), both from ../shared/data (skipped with a message without it).
// Run:   build/bin/bench_prt_bake --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <nimbus/core/frame.h>
#include <nimbus/core/sampling.h>
#include <nimbus/prt/transfer.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/scene/scene.h>

#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>
#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <vector>

using namespace nimbus;

namespace {

constexpr int kDirections = 1024; // `nimbus prt bake`'s default

struct Object {
    scene::Scene scene;
    std::unique_ptr<scene::RayTracer> tracer;
    std::vector<glm::vec3> origins; // each vertex, stepped off its surface along the normal
    std::vector<Frame> frames;      // about each vertex's normal
};

// Mesh `which` (0 bunny, 1 dragon) alone, albedo 0.8, or nullptr when ../shared/data lacks it.
const Object* objectOf(benchmark::State& state) {
    static std::unique_ptr<Object> loaded[2];
    const int which = int(state.range(0));
    if (!loaded[which]) {
        const std::filesystem::path file =
            std::filesystem::path(NIMBUS_SOURCE_DIR) / "../shared/data/meshes" / (which == 0 ? "bunny00.off" : "ChineseDragon-10kv.off");
        if (!std::filesystem::exists(file)) {
            state.SkipWithError("the mesh is in ../shared/data, which this checkout does not have");
            return nullptr;
        }
        auto o = std::make_unique<Object>();
        scene::Material m;
        m.name = "object";
        m.albedo = glm::dvec3(0.8);
        o->scene.materials.push_back(m);
        scene::ImportedMesh imported = scene::importMesh(file, glm::dmat4(1.0));
        imported.mesh.materials.assign(imported.mesh.triangles.size(), 0);
        o->scene.meshes.push_back(std::move(imported.mesh));
        o->tracer = std::make_unique<scene::RayTracer>(o->scene);
        // Area-weighted vertex normals, as the precompute takes them where a mesh has none.
        const scene::Mesh& mesh = o->scene.meshes[0];
        std::vector<glm::dvec3> normal(mesh.positions.size(), glm::dvec3(0.0));
        for (const glm::uvec3& t : mesh.triangles) {
            const glm::dvec3 a(mesh.positions[t.x]), b(mesh.positions[t.y]), c(mesh.positions[t.z]);
            for (int k = 0; k < 3; ++k) normal[t[k]] += glm::cross(b - a, c - a);
        }
        for (std::size_t v = 0; v < normal.size(); ++v) {
            if (glm::length(normal[v]) == 0.0) continue;
            const glm::dvec3 n = glm::normalize(normal[v]);
            o->origins.push_back(glm::vec3(o->tracer->offsetFrom(glm::dvec3(mesh.positions[v]), n, n)));
            o->frames.push_back(Frame::fromZ(n));
        }
        loaded[which] = std::move(o);
    }
    return loaded[which].get();
}

// Every vertex's hemisphere of directions through `trace` (rtcOccluded1M or rtcIntersect1M on
// a vertex's rays at once); the rays are built in the timed loop, as the precompute builds its.
template <typename Trace>
void rawRays(benchmark::State& state, Trace trace) {
    const Object* o = objectOf(state);
    if (!o) return;
    std::vector<glm::dvec3> local;
    fibonacciCapDirections(kDirections, 0.0, 0.0, local);
    auto* scene = static_cast<RTCScene>(o->tracer->embreeScene());
    std::int64_t rays = 0;
    for (auto _ : state) {
        tbb::parallel_for(std::size_t(0), o->origins.size(), [&](std::size_t v) {
            thread_local std::vector<RTCRayHit> buf;
            buf.resize(local.size());
            for (std::size_t k = 0; k < local.size(); ++k) {
                const glm::vec3 d(o->frames[v].toWorld(local[k]));
                RTCRayHit& rh = buf[k];
                std::memset(&rh, 0, sizeof rh);
                rh.ray.org_x = o->origins[v].x, rh.ray.org_y = o->origins[v].y, rh.ray.org_z = o->origins[v].z;
                rh.ray.dir_x = d.x, rh.ray.dir_y = d.y, rh.ray.dir_z = d.z;
                rh.ray.tfar = std::numeric_limits<float>::infinity();
                rh.ray.mask = 0xffffffffu;
                rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            }
            RTCIntersectContext ctx;
            rtcInitIntersectContext(&ctx);
            ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT; // one origin, a hemisphere
            trace(scene, &ctx, buf);
            benchmark::DoNotOptimize(buf.data());
        });
        rays += std::int64_t(o->origins.size()) * kDirections;
    }
    state.counters["rays/s"] = benchmark::Counter(double(rays), benchmark::Counter::kIsRate);
    state.counters["vertices/s"] = benchmark::Counter(double(rays) / kDirections, benchmark::Counter::kIsRate);
}

void BM_RawOccluded(benchmark::State& state) {
    rawRays(state, [](RTCScene s, RTCIntersectContext* ctx, std::vector<RTCRayHit>& buf) {
        // RTCRayHit starts with its RTCRay: a stride of sizeof(RTCRayHit) walks the rays.
        rtcOccluded1M(s, ctx, &buf[0].ray, unsigned(buf.size()), sizeof(RTCRayHit));
    });
}
BENCHMARK(BM_RawOccluded)->ArgName("mesh")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_RawIntersect(benchmark::State& state) {
    rawRays(state, [](RTCScene s, RTCIntersectContext* ctx, std::vector<RTCRayHit>& buf) {
        rtcIntersect1M(s, ctx, buf.data(), unsigned(buf.size()), sizeof(RTCRayHit));
    });
}
BENCHMARK(BM_RawIntersect)->ArgName("mesh")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Precompute(benchmark::State& state) {
    const Object* o = objectOf(state);
    if (!o) return;
    prt::TransferOptions opt;
    opt.kind = prt::TransferKind(state.range(1));
    opt.order = int(state.range(2));
    opt.directions = kDirections;
    std::int64_t rays = 0, bounces = 0, runs = 0;
    for (auto _ : state) {
        const prt::TransferField f = prt::computeTransfer(*o->tracer, opt);
        benchmark::DoNotOptimize(f.transfer.data());
        rays += std::int64_t(f.vertexCount()) * kDirections;
        bounces += f.bounces;
        ++runs;
    }
    state.counters["rays/s"] = benchmark::Counter(double(rays), benchmark::Counter::kIsRate);
    state.counters["vertices/s"] = benchmark::Counter(double(rays) / kDirections, benchmark::Counter::kIsRate);
    state.counters["bounces"] = double(bounces) / double(runs);
}
BENCHMARK(BM_Precompute)
    ->ArgsProduct({{0, 1}, {0, 1, 2}, {3, 4, 6}})
    ->ArgNames({"mesh", "kind", "order"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

} // namespace

BENCHMARK_MAIN();
