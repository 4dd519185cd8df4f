// bench_prt: the per-frame cost of a PRT object at runtime (nimbus::prt_runtime), against
// memory bandwidth measured in the same run.
//
// Shading is a dot product per vertex and channel over the transfer: a stream of
// 12 n² bytes a vertex. BM_PrtShade shades 35,000 vertices (the bunny's size) at orders 3, 4
// and 6; BM_StreamSameBytes reads a buffer of the same size with the bandwidth kernel, so
// `of_stream` is the shading's fraction of what reading its transfer alone costs in the same
// cache regime; `of_dram` is its fraction of one core's DRAM bandwidth (bench::bandwidth()).
// BM_PrtShade is the per-vertex reference (TransferField), BM_PrtShadePacked the runtime's
// vectorised path, BM_PrtShadePackedBlended the same with eight lighting points blended at each
// vertex. BM_PrtLightObject is the rest of a frame: the probe lookups and the SH rotation (1 or
// 8 points). BM_LdprtShade / BM_LdprtShadePacked: deformed LDPRT shading, the per-vertex reference
// and the packed path, on the same lobes and frames.
#include "machine_limits.h"
#include "probe_builders.h"

#include <nimbus/prt/lobes.h>
#include <nimbus/prt/probe_lighting.h>

#include <glm/geometric.hpp>

#include <benchmark/benchmark.h>

#include <map>
#include <vector>

using namespace nimbus;

namespace {

constexpr std::size_t kVertices = 35000;

const prt::TransferField& field(int order) {
    static std::map<int, prt::TransferField> cache;
    auto it = cache.find(order);
    if (it != cache.end()) return it->second;
    SplitMix64 rng{std::uint64_t(order)};
    prt::TransferField f;
    f.order = order;
    for (std::size_t v = 0; v < kVertices; ++v) {
        f.positions.push_back(glm::vec3(float(rng.uniform()), float(rng.uniform()), float(rng.uniform())));
        f.normals.push_back(test::randomDirection(rng));
        f.albedo.push_back(glm::vec3(0.8f));
    }
    f.transfer.resize(kVertices * std::size_t(order * order) * 3);
    for (float& t : f.transfer) t = float(rng.uniform() - 0.3);
    return cache.emplace(order, std::move(f)).first->second;
}

std::vector<glm::vec3> lighting(int order) {
    SplitMix64 rng(7);
    std::vector<glm::vec3> l(std::size_t(order * order));
    for (glm::vec3& c : l) c = glm::vec3(float(rng.uniform()), float(rng.uniform()), float(rng.uniform()));
    return l;
}

double transferBytes(int order) { return double(kVertices) * 12.0 * order * order; }

void BM_PrtShade(benchmark::State& state) {
    const int order = int(state.range(0));
    const prt::TransferField& f = field(order);
    const std::vector<glm::vec3> l = lighting(order);
    std::vector<glm::vec3> out(kVertices);
    for (auto _ : state) {
        prt::shade(f, l, out);
        benchmark::DoNotOptimize(out.data());
    }
    const double bytes = transferBytes(order) + 12.0 * kVertices; // the transfer in, the radiance out
    state.SetBytesProcessed(std::int64_t(double(state.iterations()) * bytes));
    state.SetItemsProcessed(state.iterations() * std::int64_t(kVertices));
    state.counters["of_dram"] = benchmark::Counter(double(state.iterations()) * bytes / bench::bandwidth(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PrtShade)->ArgName("order")->Arg(3)->Arg(4)->Arg(6)->Unit(benchmark::kMicrosecond);

// The runtime's path: the packed layout (Note [Packed shading]).
void BM_PrtShadePacked(benchmark::State& state) {
    const int order = int(state.range(0));
    const prt::PackedTransfer p = prt::packTransfer(field(order));
    const std::vector<glm::vec3> l = lighting(order);
    std::vector<glm::vec3> out(kVertices);
    for (auto _ : state) {
        prt::shade(p, l, out);
        benchmark::DoNotOptimize(out.data());
    }
    const double bytes = transferBytes(order) + 12.0 * kVertices;
    state.SetBytesProcessed(std::int64_t(double(state.iterations()) * bytes));
    state.SetItemsProcessed(state.iterations() * std::int64_t(kVertices));
    state.counters["of_dram"] = benchmark::Counter(double(state.iterations()) * bytes / bench::bandwidth(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PrtShadePacked)->ArgName("order")->Arg(3)->Arg(4)->Arg(6)->Unit(benchmark::kMicrosecond);

// The baseline: the same number of bytes as the transfer, read by the bandwidth kernel.
void BM_StreamSameBytes(benchmark::State& state) {
    const int order = int(state.range(0));
    const std::vector<float> buffer(std::size_t(transferBytes(order) / 4.0) + 3 * kVertices, 1.0f);
    for (auto _ : state) benchmark::DoNotOptimize(bench::streamSum(buffer.data(), buffer.size()));
    state.SetBytesProcessed(std::int64_t(double(state.iterations()) * 4.0 * double(buffer.size())));
    state.SetItemsProcessed(state.iterations() * std::int64_t(kVertices));
}
BENCHMARK(BM_StreamSameBytes)->ArgName("order")->Arg(3)->Arg(4)->Arg(6)->Unit(benchmark::kMicrosecond);

void BM_PrtLightObject(benchmark::State& state) {
    const int order = int(state.range(0));
    static const runtime::ProbeVolume probes([] {
        lattice::ProbeField f = test::syntheticField(3, {16, 8, 16}, 11, {0.0, 0.0, 0.0});
        test::addRuntimeLights(f, 12);
        return f;
    }());
    const prt::PackedTransfer p = prt::packTransfer(field(order));
    prt::ProbeLightingOptions o;
    o.samplePoints = int(state.range(1));
    prt::ObjectPose pose;
    pose.translation = {1.0, 1.5, 3.0};
    for (auto _ : state) benchmark::DoNotOptimize(prt::lightObject(probes, p, pose, o));
}
// Shading with the eight corners' lighting blended at each vertex.
void BM_PrtShadePackedBlended(benchmark::State& state) {
    const int order = int(state.range(0));
    const prt::PackedTransfer p = prt::packTransfer(field(order));
    prt::ObjectLighting lit;
    lit.order = order;
    lit.boxLo = p.boxLo;
    lit.boxHi = p.boxHi;
    for (int c = 0; c < 8; ++c) lit.sh.push_back(lighting(order));
    std::vector<glm::vec3> out(kVertices);
    for (auto _ : state) {
        prt::shade(p, lit, out);
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(state.iterations() * std::int64_t(kVertices));
}
BENCHMARK(BM_PrtShadePackedBlended)->ArgName("order")->Arg(3)->Arg(4)->Arg(6)->Unit(benchmark::kMicrosecond);

BENCHMARK(BM_PrtLightObject)->ArgNames({"order", "points"})->Args({3, 1})->Args({6, 1})->Args({3, 8})->Args({6, 8})->Unit(benchmark::kMicrosecond);

// LDPRT: K zonal lobes a vertex turned by each vertex's deformed frame (a basis evaluation a
// lobe, then a dot product a band), against the rigid packed shading above.
// Random lobes and turned frames for 35,000 vertices (a deforming object's frame).
struct LdprtCase {
    prt::LobeTransfer lobes;
    std::vector<glm::mat3> frames;
};
const LdprtCase& ldprtCase(int order, int lobes) {
    static std::map<int, LdprtCase> cache;
    auto it = cache.find(order * 16 + lobes);
    if (it != cache.end()) return it->second;
    SplitMix64 rng{std::uint64_t(order * 16 + lobes)};
    LdprtCase c;
    prt::LobeTransfer& t = c.lobes;
    t.order = order;
    t.lobes = lobes;
    for (std::size_t v = 0; v < kVertices; ++v) {
        t.normals.push_back(test::randomDirection(rng));
        for (int j = 0; j < lobes; ++j) t.axes.push_back(test::randomDirection(rng));
        const glm::vec3 a = test::randomDirection(rng), b = glm::normalize(glm::cross(a, test::randomDirection(rng)));
        c.frames.emplace_back(b, glm::cross(a, b), a);
    }
    t.coefficients.resize(kVertices * std::size_t(lobes * order) * 3);
    for (float& g : t.coefficients) g = float(rng.uniform() - 0.3);
    return cache.emplace(order * 16 + lobes, std::move(c)).first->second;
}

// LDPRT shading, the per-vertex reference (LobeTransfer).
void BM_LdprtShade(benchmark::State& state) {
    const LdprtCase& c = ldprtCase(int(state.range(0)), int(state.range(1)));
    const std::vector<glm::vec3> l = lighting(c.lobes.order);
    std::vector<glm::vec3> out(kVertices);
    for (auto _ : state) {
        prt::shadeLobes(c.lobes, c.frames, l, out);
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(state.iterations() * std::int64_t(kVertices));
}
BENCHMARK(BM_LdprtShade)->ArgNames({"order", "lobes"})->Args({3, 1})->Args({3, 2})->Args({3, 4})->Args({6, 1})->Args({6, 4})->Unit(benchmark::kMicrosecond);

// The runtime's path: the packed lobes (Note [Packed lobes]) on the same vertices and frames.
void BM_LdprtShadePacked(benchmark::State& state) {
    const LdprtCase& c = ldprtCase(int(state.range(0)), int(state.range(1)));
    const prt::PackedLobes p = prt::packLobes(c.lobes);
    const std::vector<glm::vec3> l = lighting(c.lobes.order);
    std::vector<glm::vec3> out(kVertices);
    for (auto _ : state) {
        prt::shadeLobes(p, c.frames, l, out);
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(state.iterations() * std::int64_t(kVertices));
}
BENCHMARK(BM_LdprtShadePacked)->ArgNames({"order", "lobes"})->Args({3, 1})->Args({3, 2})->Args({3, 4})->Args({6, 1})->Args({6, 4})->Unit(benchmark::kMicrosecond);

BENCHMARK(bench::BM_MemoryBandwidth)->Unit(benchmark::kMillisecond);

} // namespace

BENCHMARK_MAIN();
