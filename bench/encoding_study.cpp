// What a file's encoding costs the runtime, in one run (docs/benchmarks.md, "Storage
// encodings"): each file is loaded with ProbeVolume::tryLoad (median of 5) and sampled with
// irradianceBatch over a 1,024 × 1,024 raster through the lattice (median of 7), and its
// irradiance is compared with the first file's at 2²⁰ random points and normals in the
// lattice's box: the change (RGB distance over √3, relative to the first file's value floored
// at 10% of its mean, the bake's error measure) as mean, p95, p99 and largest, and the points
// whose irradiance is negative in some channel. GLM and the runtime only.
//   encoding_study REFERENCE.nprobe OTHER.nprobe…   (the same bake in several encodings)
#include <nimbus/core/random.h>
#include <nimbus/runtime/probe_volume.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

using namespace nimbus;

namespace {
using Clock = std::chrono::steady_clock;
double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}
struct Points {
    std::vector<float> px, py, pz, nx, ny, nz;
    explicit Points(std::size_t n) : px(n), py(n), pz(n), nx(n), ny(n), nz(n) {}
};
} // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: encoding_study REFERENCE.nprobe [OTHER.nprobe...]\n");
        return 2;
    }
    std::vector<runtime::ProbeVolume> volumes;
    std::vector<double> loadSeconds;
    for (int a = 1; a < argc; ++a) {
        std::vector<double> t;
        for (int k = 0; k < 5; ++k) {
            const auto t0 = Clock::now();
            runtime::LoadResult r = runtime::ProbeVolume::tryLoad(argv[a]);
            t.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
            if (!r) {
                std::fprintf(stderr, "encoding_study: %s\n", r.error.c_str());
                return 1;
            }
            if (k == 4) volumes.push_back(std::move(*r.volume));
        }
        loadSeconds.push_back(median(t));
    }
    const auto& L = volumes[0].field().layout;
    const glm::vec3 lo(L.origin), ext = float(L.spacing) * glm::vec3(L.dims - 1);
    // The raster (timing): a plane at 40% of the lattice's height, normals up.
    const std::size_t side = 1024, n = side * side;
    Points raster(n);
    for (std::size_t i = 0; i < n; ++i) {
        raster.px[i] = lo.x + ext.x * float(i % side) / float(side);
        raster.py[i] = lo.y + 0.4f * ext.y;
        raster.pz[i] = lo.z + ext.z * float(i / side) / float(side);
        raster.nx[i] = 0.0f, raster.ny[i] = 1.0f, raster.nz[i] = 0.0f;
    }
    // The random points (the change).
    Points random(n);
    SplitMix64 rng(7);
    for (std::size_t i = 0; i < n; ++i) {
        random.px[i] = lo.x + ext.x * float(rng.uniform());
        random.py[i] = lo.y + ext.y * float(rng.uniform());
        random.pz[i] = lo.z + ext.z * float(rng.uniform());
        const double z = 2.0 * rng.uniform() - 1.0, phi = 6.283185307179586 * rng.uniform(), s = std::sqrt(1.0 - z * z);
        random.nx[i] = float(s * std::cos(phi)), random.ny[i] = float(z), random.nz[i] = float(s * std::sin(phi));
    }
    std::vector<float> r0(n), g0(n), b0(n), r(n), g(n), b(n);
    volumes[0].irradianceBatch(random.px, random.py, random.pz, random.nx, random.ny, random.nz, r0, g0, b0);
    double mean0 = 0.0;
    for (std::size_t i = 0; i < n; ++i) mean0 += (double(r0[i]) + double(g0[i]) + double(b0[i])) / 3.0 / double(n);
    const double floor = 0.1 * mean0;
    std::printf("%-28s %8s %9s %12s %9s %9s %9s %9s %10s\n", "file", "load ms", "batch M/s", "bytes held", "mean", "p95", "p99", "largest", "negative");
    for (std::size_t v = 0; v < volumes.size(); ++v) {
        std::vector<double> t;
        float sink = 0.0f;
        for (int k = 0; k < 7; ++k) {
            const auto t0 = Clock::now();
            volumes[v].irradianceBatch(raster.px, raster.py, raster.pz, raster.nx, raster.ny, raster.nz, r, g, b);
            t.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
            sink += r[n / 2];
        }
        volumes[v].irradianceBatch(random.px, random.py, random.pz, random.nx, random.ny, random.nz, r, g, b);
        std::vector<double> change(n);
        double mean = 0.0;
        std::size_t negative = 0;
        for (std::size_t i = 0; i < n; ++i) {
            const double dr = double(r[i]) - double(r0[i]), dg = double(g[i]) - double(g0[i]), db = double(b[i]) - double(b0[i]);
            change[i] = std::sqrt((dr * dr + dg * dg + db * db) / 3.0) / std::max(floor, (double(r0[i]) + double(g0[i]) + double(b0[i])) / 3.0);
            mean += change[i] / double(n);
            negative += r[i] < 0.0f || g[i] < 0.0f || b[i] < 0.0f;
        }
        std::sort(change.begin(), change.end());
        std::printf("%-28s %8.1f %9.2f %12zu %8.4f%% %8.4f%% %8.4f%% %8.3f%% %10zu%s\n", argv[v + 1], 1e3 * loadSeconds[v], double(n) / median(t) * 1e-6,
                    volumes[v].bytes(), 100 * mean, 100 * change[n * 95 / 100], 100 * change[n * 99 / 100], 100 * change[n - 1], negative,
                    std::isfinite(sink) ? "" : " (non-finite)");
    }
    return 0;
}
