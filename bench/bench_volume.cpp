// bench_volume: cloud PRT costs, each beside a baseline from the same run.
//   * relight (J = T·L for every voxel, order 4) at 128³ and 256³, one core, against the
//     streaming-read bandwidth of its own transfer array measured right after each iteration
//     (counters read_GBps and share_of_bw), against the 256 MB streaming read of
//     BM_MemoryBandwidth and against a plain streaming sum over the same array
//     (BM_ReadTransfer); a relight is bandwidth-bound;
//   * precompute time against resolution (the procedural cloud at 64³ and 128³, the Disney
//     cloud at 1/16 when ../shared/data has it), per bounce and for the direct transfer; a
//     bounce of the Disney cloud against the sweep of the start of issue 19, in the same
//     iteration (BM_BounceDisneyVsIssueStart);
//   * render time of a 512² frame; the ray march over the Disney cloud at 128² and 1920×1080,
//     with and without skipping empty bricks, against OpenVDB's VolumeRayIntersector finding
//     the same rays' active intervals (BM_VdbIntervalsDisney), and with the sun's single
//     scattering corrected (BM_MarchDisneySun); the per-frame sun sweep (BM_SunSweepDisney)
//     against the memory bandwidth.
// With --study it prints instead the accuracy tables of docs/benchmarks.md: the transfer
// against the delta-tracking reference by SH order and by bounce count, and the forward
// scattering table of docs/cloud.md.
// Run: build/bin/bench_volume --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//      build/bin/bench_volume --study
#include "bench_main.h"
#include "cloud_sweep_baseline.h"
#include "machine_limits.h"
#include "test_data.h"

#include <nimbus/cloud/medium.h>
#include <nimbus/cloud/render.h>
#include <nimbus/cloud/transfer.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/random.h>

#include <benchmark/benchmark.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/RayIntersector.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <optional>
#include <vector>

using namespace nimbus;

namespace {

// Every voxel active, random transfer: the relight's memory traffic at full size.
cloud::TransferField syntheticField(int resolution, int order) {
    cloud::TransferField f;
    f.medium.dims = glm::ivec3(resolution);
    f.medium.density.assign(f.medium.voxelCount(), 1.0f);
    f.order = order;
    f.active.resize(f.medium.voxelCount());
    for (std::size_t i = 0; i < f.active.size(); ++i) f.active[i] = std::uint32_t(i);
    f.allocate();
    SplitMix64 rng(1);
    for (float& t : f.transfer) t = float(rng.uniform());
    return f;
}

BENCHMARK(bench::BM_MemoryBandwidth)->Unit(benchmark::kMillisecond);

void BM_Relight(benchmark::State& state) {
    const int res = int(state.range(0)), order = 4;
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    const cloud::TransferField f = syntheticField(res, order);
    const sh::RadianceSH L = cloud::builtInSky(order);
    std::vector<float> radiance;
    cloud::relight(f, L, radiance); // first touch
    // Each timed relight is followed by an untimed streaming read of its own transfer array,
    // so that the bandwidth it is compared with is measured on the same pages at the same
    // moment (this shared machine's bandwidth moves by a third from minute to minute).
    double readSeconds = 0.0;
    for (auto _ : state) {
        cloud::relight(f, L, radiance);
        benchmark::DoNotOptimize(radiance.data());
        state.PauseTiming();
        const auto t0 = std::chrono::steady_clock::now();
        benchmark::DoNotOptimize(bench::streamSum(f.transfer.data(), f.transfer.size()));
        readSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        state.ResumeTiming();
    }
    // Per voxel: n² floats of transfer, one run index per 8 voxels, 3 floats of output.
    const double bytesPerVoxel = double(order * order) * 4 + 4.0 / 8 + 12;
    const double bytes = double(state.iterations()) * bytesPerVoxel * double(f.active.size());
    const double readBandwidth = double(state.iterations()) * double(f.transfer.size() * sizeof(float)) / readSeconds;
    state.SetBytesProcessed(std::int64_t(bytes));
    state.counters["voxels"] = double(f.active.size());
    state.counters["read_GBps"] = readBandwidth * 1e-9;
    // (bytes / read bandwidth) seconds of ideal streaming over the seconds taken: the share
    // of the bandwidth (printed with a "/s" that Google Benchmark adds to rates).
    state.counters["share_of_bw"] = benchmark::Counter(bytes / readBandwidth, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Relight)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond)->Iterations(10);

// Baseline at the same size: a plain streaming sum over the same transfer array (what a
// relight could at best cost if writing its output were free).
void BM_ReadTransfer(benchmark::State& state) {
    const cloud::TransferField f = syntheticField(int(state.range(0)), 4);
    for (auto _ : state) benchmark::DoNotOptimize(bench::streamSum(f.transfer.data(), f.transfer.size()));
    state.SetBytesProcessed(state.iterations() * std::int64_t(f.transfer.size() * sizeof(float)));
}
BENCHMARK(BM_ReadTransfer)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond)->Iterations(10);

// The Disney cloud at 1/16 from ../shared/data, loaded once, at density scale 1 (the CLI's
// default for files); null, and the benchmark skipped, when the data is not there.
const cloud::Medium* disneyCloud(benchmark::State& state) {
    static const std::optional<cloud::Medium> m = []() -> std::optional<cloud::Medium> {
        const auto file = test::sharedData("volumes/wdas_cloud/wdas_cloud_sixteenth.vdb");
        if (!file) return std::nullopt;
        cloud::Medium c = cloud::loadMedium(*file);
        c.densityScale = 1.0;
        return c;
    }();
    if (!m) state.SkipWithError("../shared/data/volumes/wdas_cloud not present");
    return m ? &*m : nullptr;
}

// The Disney cloud thinned to 0.17 optical depths per voxel, where the transfer is accurate
// (density scale 0.05), for the precompute's timings.
constexpr double kThinDisneyDensityScale = 0.05;

void precompute(benchmark::State& state, const cloud::Medium& m, int bounces, int sweepGroup = cloud::kMaxSweepGroup) {
    cloud::TransferOptions o;
    o.order = 4;
    o.sweepGroup = sweepGroup;
    o.maxBounces = bounces;
    o.tolerance = 0.0; // a fixed number of bounces, for comparable timings
    cloud::TransferReport rep;
    for (auto _ : state) {
        const cloud::TransferField f = cloud::precomputeTransfer(m, o, rep);
        benchmark::DoNotOptimize(f.transfer.data());
    }
    state.counters["box_voxels"] = double(rep.boxVoxels);
    state.counters["active_voxels"] = double(rep.activeVoxels);
    state.counters["direct_s"] = rep.bounces[0].seconds;
    state.counters["per_bounce_s"] = bounces > 0 ? rep.bounces[1].seconds : 0.0;
    // A bounce's cost per active voxel and direction, to set beside the bytes it must move.
    if (bounces > 0) state.counters["bounce_ns_per_voxel_direction"] = 1e9 * rep.bounces[1].seconds / (double(rep.activeVoxels) * rep.directions);
}

void BM_PrecomputeProcedural(benchmark::State& state) {
    precompute(state, cloud::proceduralCloud({int(state.range(0)), 10.0, 1}), 4);
}
BENCHMARK(BM_PrecomputeProcedural)->Arg(64)->Arg(128)->Unit(benchmark::kSecond)->Iterations(1);

// Argument: TransferOptions::sweepGroup; 1 sweeps one direction at a time, the baseline of
// Note [Sweep groups] in the same run.
void BM_PrecomputeDisney(benchmark::State& state) {
    const cloud::Medium* disney = disneyCloud(state);
    if (!disney) return;
    cloud::Medium m = *disney;
    m.densityScale = kThinDisneyDensityScale;
    precompute(state, m, 2, int(state.range(0)));
}
BENCHMARK(BM_PrecomputeDisney)->ArgName("sweep_group")->Arg(1)->Arg(8)->Unit(benchmark::kSecond)->Iterations(1);

// The sweep against the one nimbus had when issue 19 was filed (bench/cloud_sweep_baseline.h,
// one direction at a time over the whole box), one bounce each of the Disney cloud at 1/16,
// order 4, 64 directions, from the same direct transfer, in the same iteration: counters
// bounce_s (precomputeTransfer's first bounce), issue_start_bounce_s and their ratio speedup;
// max_difference, the largest difference between the two bounces over their largest value,
// shows they compute the same thing (float rounding and expNegative only).
void BM_BounceDisneyVsIssueStart(benchmark::State& state) {
    const cloud::Medium* disney = disneyCloud(state);
    if (!disney) return;
    cloud::Medium m = *disney;
    m.densityScale = kThinDisneyDensityScale;
    cloud::TransferOptions o;
    o.order = 4;
    o.tolerance = 0.0;
    o.maxBounces = 0;
    cloud::TransferReport rep;
    const cloud::TransferField direct = cloud::precomputeTransfer(m, o, rep);
    const int n = o.order * o.order;
    std::vector<float> last(direct.active.size() * std::size_t(n));
    for (std::size_t a = 0; a < direct.active.size(); ++a)
        for (int k = 0; k < n; ++k) last[a * std::size_t(n) + std::size_t(k)] = direct.transfer[direct.at(a, k)];
    o.maxBounces = 1;
    double current = 0.0, start = 0.0, difference = 0.0;
    for (auto _ : state) {
        const std::vector<float> next = bench::baseline::bounce(m, o.order, rep.directions, last, start);
        const cloud::TransferField f = cloud::precomputeTransfer(m, o, rep);
        current = rep.bounces.at(1).seconds;
        double largest = 0.0, worst = 0.0;
        for (std::size_t a = 0; a < f.active.size(); ++a)
            for (int k = 0; k < n; ++k) {
                const double b = double(f.transfer[f.at(a, k)]) - double(last[a * std::size_t(n) + std::size_t(k)]);
                largest = std::max(largest, std::abs(b));
                worst = std::max(worst, std::abs(b - double(next[a * std::size_t(n) + std::size_t(k)])));
            }
        difference = worst / largest;
    }
    state.counters["bounce_s"] = current;
    state.counters["issue_start_bounce_s"] = start;
    state.counters["speedup"] = start / current;
    state.counters["max_difference"] = difference;
    state.counters["bounce_ns_per_voxel_direction"] = 1e9 * current / (double(rep.activeVoxels) * rep.directions);
}
BENCHMARK(BM_BounceDisneyVsIssueStart)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

void BM_Render512(benchmark::State& state) {
    cloud::TransferOptions o;
    o.maxBounces = 2;
    cloud::TransferReport rep;
    const cloud::TransferField f = cloud::precomputeTransfer(cloud::proceduralCloud({64, 10.0, 1}), o, rep);
    std::vector<float> radiance;
    cloud::relight(f, cloud::builtInSky(4), radiance);
    const cloud::Camera cam = cloud::defaultCamera(f.medium, 512, 512);
    for (auto _ : state) benchmark::DoNotOptimize(cloud::renderCloud(f.medium, radiance, nullptr, cam).data());
}
BENCHMARK(BM_Render512)->Unit(benchmark::kMillisecond);

// The Disney cloud as a field of g = 0.85, for the sun's single scattering.
cloud::TransferField disneyField(const cloud::Medium& m) {
    cloud::TransferField f;
    f.medium = m;
    f.g = 0.85;
    return f;
}

// The ray march over the Disney cloud at 1/16 (density scale 1, the CLI's default for files),
// with and without skipping empty bricks (the same image), against OpenVDB's hierarchical DDA
// (tools::VolumeRayIntersector) over the same density grid: it only finds each camera ray's
// intervals of active voxels, the empty-space skipping alone, without shading them.
// Counter: pixels_per_s (2 threads). Arguments: width, height.
void marchDisney(benchmark::State& state, bool skip, bool sun) {
    const cloud::Medium* m = disneyCloud(state);
    if (!m) return;
    const std::vector<float> radiance(m->voxelCount() * 3, 1.0f); // the march's cost does not depend on J
    const cloud::Camera cam = cloud::defaultCamera(*m, int(state.range(0)), int(state.range(1)));
    cloud::MarchOptions o;
    o.skipEmpty = skip;
    std::optional<cloud::SunScattering> ss;
    if (sun) ss = cloud::sunScattering(disneyField(*m), cloud::builtInSun());
    for (auto _ : state) benchmark::DoNotOptimize(cloud::renderCloud(*m, radiance, nullptr, cam, o, ss ? &*ss : nullptr).data());
    state.counters["pixels_per_s"] = benchmark::Counter(double(cam.width) * cam.height, benchmark::Counter::kIsIterationInvariantRate);
}
void BM_MarchDisney(benchmark::State& state) { marchDisney(state, true, false); }
void BM_MarchDisneyNoSkip(benchmark::State& state) { marchDisney(state, false, false); }
// With the sun's single scattering corrected (Note [Forward scattering]): a fifth channel and a
// second transmittance per sample, against BM_MarchDisney.
void BM_MarchDisneySun(benchmark::State& state) { marchDisney(state, true, true); }
BENCHMARK(BM_MarchDisney)->Args({128, 128})->Args({1920, 1080})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_MarchDisneyNoSkip)->Args({128, 128})->Args({1920, 1080})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_MarchDisneySun)->Args({128, 128})->Args({1920, 1080})->Unit(benchmark::kMillisecond)->UseRealTime();

// The per-frame sweep of the sun's optical depth over the Disney cloud's box (sunScattering()),
// against BM_MemoryBandwidth: box_GBps counts 8 bytes a box voxel (its extinction read, its
// optical depth written), the least a pass over the box moves.
void BM_SunSweepDisney(benchmark::State& state) {
    const cloud::Medium* m = disneyCloud(state);
    if (!m) return;
    const cloud::TransferField f = disneyField(*m);
    for (auto _ : state) benchmark::DoNotOptimize(cloud::sunScattering(f, cloud::builtInSun()).opticalDepth.data());
    state.counters["box_voxels_per_s"] = benchmark::Counter(double(m->voxelCount()), benchmark::Counter::kIsIterationInvariantRate);
    state.counters["box_GBps"] = benchmark::Counter(8e-9 * double(m->voxelCount()), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_SunSweepDisney)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_VdbIntervalsDisney(benchmark::State& state) {
    const cloud::Medium* m = disneyCloud(state);
    if (!m) return;
    openvdb::initialize();
    openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(0.0f);
    openvdb::math::Transform::Ptr xform = openvdb::math::Transform::createLinearTransform(m->voxelSize);
    xform->postTranslate(openvdb::Vec3d(m->origin.x, m->origin.y, m->origin.z));
    grid->setTransform(xform);
    {
        auto acc = grid->getAccessor();
        for (std::size_t i = 0; i < m->voxelCount(); ++i)
            if (m->density[i] > 0.0f) {
                const glm::ivec3 p = m->coord(i);
                acc.setValue(openvdb::Coord(p.x, p.y, p.z), m->density[i]);
            }
    }
    const cloud::Camera cam = cloud::defaultCamera(*m, int(state.range(0)), int(state.range(1)));
    const glm::dvec3 fwd = glm::normalize(cam.target - cam.eye), right = glm::normalize(glm::cross(fwd, glm::dvec3(0, 1, 0))),
                     up = glm::cross(right, fwd);
    const double tanHalf = std::tan(0.5 * cam.fovDegrees * std::numbers::pi / 180.0), aspect = double(cam.width) / cam.height;
    for (auto _ : state) {
        std::vector<double> length(std::size_t(cam.height), 0.0);
        tbb::parallel_for(0, cam.height, [&](int row) {
            openvdb::tools::VolumeRayIntersector<openvdb::FloatGrid> intersector(*grid);
            double sum = 0.0;
            for (int col = 0; col < cam.width; ++col) {
                const double sx = (2.0 * (col + 0.5) / cam.width - 1.0) * tanHalf * aspect, sy = (1.0 - 2.0 * (row + 0.5) / cam.height) * tanHalf;
                const glm::dvec3 d = glm::normalize(fwd + sx * right + sy * up);
                const openvdb::math::Ray<double> ray(openvdb::Vec3d(cam.eye.x, cam.eye.y, cam.eye.z), openvdb::Vec3d(d.x, d.y, d.z));
                if (!intersector.setWorldRay(ray)) continue;
                double t0 = 0.0, t1 = 0.0;
                while (intersector.march(t0, t1)) sum += t1 - t0;
            }
            length[std::size_t(row)] = sum;
        });
        benchmark::DoNotOptimize(length.data());
    }
    state.counters["pixels_per_s"] = benchmark::Counter(double(cam.width) * cam.height, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_VdbIntervalsDisney)->Args({128, 128})->Args({1920, 1080})->Unit(benchmark::kMillisecond)->UseRealTime();

// Forward scattering (docs/cloud.md): the Disney cloud at 1/16 (density scale 0.05, albedo
// 0.9, order 3) under the built-in sky and its sun, the camera on the line through the centre
// towards the sun (sun behind the cloud, beside it, in front); the sum of a 16 × 16 image,
// the similarity relation alone and with the sun's single scattering corrected, against
// referenceRadianceHG() with the same sky and a delta sun (green channel).
void forwardScatteringStudy() {
    const auto file = test::sharedData("volumes/wdas_cloud/wdas_cloud_sixteenth.vdb");
    if (!file) {
        std::printf("\n(forward scattering skipped: ../shared/data/volumes/wdas_cloud not present)\n");
        return;
    }
    std::printf("\nForward scattering, Disney cloud 1/16, density scale 0.05, albedo 0.9, order 3, 16 x 16 pixels\n\n");
    std::printf("| g | sun | similarity alone | corrected | reference +- |\n|---|---|---|---|---|\n");
    const cloud::DeltaSun sun = cloud::builtInSun();
    const sh::RadianceSH sky = cloud::builtInSky(1, false);
    for (const double g : {0.0, 0.5, 0.85}) {
        cloud::Medium m = cloud::loadMedium(*file);
        m.densityScale = kThinDisneyDensityScale;
        m.albedo = 0.9;
        m.g = g;
        cloud::TransferOptions o;
        o.order = 3;
        cloud::TransferReport rep;
        const cloud::TransferField f = cloud::precomputeTransfer(m, o, rep);
        std::vector<float> J;
        cloud::relight(f, cloud::builtInSky(3), J);
        const cloud::SunScattering ss = cloud::sunScattering(f, sun);
        const glm::dvec3 c = m.centre(), side = glm::normalize(glm::cross(sun.direction, glm::dvec3(0, 0, 1)));
        const double R = 0.5 * glm::length(m.voxelSize * glm::dvec3(m.dims));
        const char* names[] = {"behind", "beside", "in front"};
        int which = 0;
        for (const glm::dvec3& toEye : {-sun.direction, side, sun.direction}) {
            cloud::Camera cam;
            cam.width = cam.height = 16;
            cam.target = c;
            cam.eye = c + toEye * (R / std::tan(0.5 * cam.fovDegrees * std::numbers::pi / 180.0));
            const std::vector<float> plain = cloud::renderCloud(f.medium, J, nullptr, cam), corrected = cloud::renderCloud(f.medium, J, nullptr, cam, {}, &ss);
            const ViewFrame view = lookAt(cam.eye, cam.target, "forward scattering study"); // renderCloud's frame
            const double tanHalf = std::tan(0.5 * cam.fovDegrees * std::numbers::pi / 180.0);
            double a = 0.0, b = 0.0, want = 0.0, var = 0.0;
            for (int row = 0; row < cam.height; ++row)
                for (int col = 0; col < cam.width; ++col) {
                    const double sx = (2.0 * (col + 0.5) / cam.width - 1.0) * tanHalf, sy = (1.0 - 2.0 * (row + 0.5) / cam.height) * tanHalf;
                    const cloud::ScatterEstimate e =
                        cloud::referenceRadianceHG(m, cam.eye, glm::normalize(view.forward + sx * view.right + sy * view.up), sky, sun, 200, 11 + std::uint64_t(row * 16 + col));
                    want += e.mean.y;
                    var += e.standardError.y * e.standardError.y;
                    const std::size_t px = (std::size_t(row) * 16 + std::size_t(col)) * 3 + 1;
                    a += double(plain[px]);
                    b += double(corrected[px]);
                }
            std::printf("| %.2f | %s | %+.1f%% | %+.1f%% | %.1f%% |\n", g, names[which++], 100 * (a / want - 1), 100 * (b / want - 1), 100 * std::sqrt(var) / want);
            std::fflush(stdout);
        }
    }
}

// The accuracy tables: J at points of a medium, PRT against the delta-tracking reference
// under sky + sun given at order 8 (the "true" lighting; PRT sees its truncation).
void study() {
    struct Case {
        const char* name;
        cloud::Medium medium;
        std::vector<glm::ivec3> points;
        std::vector<int> orders, bounces; // the order study runs at the last bounce count, the bounce study at order 4
    };
    std::vector<Case> cases;
    {
        cloud::Medium s = cloud::homogeneousSphere(33, 1.0, 2.0, 0.9);
        cases.push_back({"homogeneous sphere (33³, σR = 2, albedo 0.9)", s, {{16, 16, 16}, {16, 24, 16}, {24, 16, 16}, {16, 16, 8}, {10, 22, 20}},
                         {3, 4, 5, 6}, {0, 1, 2, 4, 8, 32}});
    }
    if (const auto file = test::sharedData("volumes/wdas_cloud/wdas_cloud_sixteenth.vdb")) {
        cloud::Medium m = cloud::loadMedium(*file);
        m.densityScale = kThinDisneyDensityScale;
        m.albedo = 0.9;
        std::vector<glm::ivec3> pts;
        SplitMix64 rng(4);
        while (pts.size() < 5) {
            const glm::ivec3 p(int(rng.uniform() * m.dims.x), int(rng.uniform() * m.dims.y), int(rng.uniform() * m.dims.z));
            if (m.density[m.index(p)] > 0.2f) pts.push_back(p);
        }
        cases.push_back({"Disney cloud 1/16 (123×84×152, 3.33 m voxels, σ = 0.05 density /m, albedo 0.9)", m, pts, {3, 4, 5}, {0, 2, 8, 16}});
    } else {
        std::printf("(Disney cloud skipped: ../shared/data/volumes/wdas_cloud not present)\n");
    }
    const sh::RadianceSH truth = cloud::builtInSky(8);
    for (const Case& c : cases) {
        std::printf("\n%s, %zu points, reference 20,000 paths each\n\n", c.name, c.points.size());
        std::vector<glm::dvec3> ref;
        std::vector<double> noise;
        for (const glm::ivec3& p : c.points) {
            const cloud::ScatterEstimate e = cloud::referenceScattered(c.medium, c.medium.position(p), truth, 20000, 9);
            ref.push_back(e.mean);
            noise.push_back(glm::length(e.standardError) / glm::length(e.mean));
        }
        double meanNoise = 0.0;
        for (double v : noise) meanNoise += v / double(noise.size());
        std::printf("| order | bounces | mean rel. error | max | precompute |\n|---|---|---|---|---|\n");
        std::fflush(stdout);
        for (const int order : c.orders)
            for (const int bounces : c.bounces) {
                if (order != 4 && bounces != c.bounces.back()) continue;
                cloud::TransferOptions o;
                o.order = order;
                o.maxBounces = bounces;
                o.tolerance = 1e-4;
                cloud::TransferReport rep;
                const cloud::TransferField f = cloud::precomputeTransfer(c.medium, o, rep);
                sh::RadianceSH L(order);
                for (int k = 0; k < order * order; ++k) L[k] = truth[k];
                std::vector<float> J;
                cloud::relight(f, L, J);
                double mean = 0.0, worst = 0.0;
                for (std::size_t i = 0; i < c.points.size(); ++i) {
                    const std::size_t vi = f.medium.index(c.points[i]);
                    const glm::dvec3 got(J[3 * vi], J[3 * vi + 1], J[3 * vi + 2]);
                    const double e = glm::length(got - ref[i]) / glm::length(ref[i]);
                    mean += e / double(c.points.size());
                    worst = std::max(worst, e);
                }
                std::printf("| %d | %d%s | %.1f%% | %.1f%% | %.1f s |\n", order, int(rep.bounces.size()) - 1, rep.converged ? " (converged)" : "",
                            100 * mean, 100 * worst, rep.seconds);
            }
        std::printf("\n(reference noise %.1f%% mean relative standard error)\n", 100 * meanNoise);
        std::fflush(stdout);
    }
    forwardScatteringStudy();
}

} // namespace

int main(int argc, char** argv) { return nimbus::bench::benchMain(argc, argv, "--study", study); }
