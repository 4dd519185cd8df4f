// The batch kernel against the scalar path on the same points, in the same run: a check that
// a build's vector code is in use (issue 17: the aarch64 build under qemu, where the ratio,
// not the speed, means something). GLM and the runtime only, so it builds wherever the runtime
// does; not a Google Benchmark (that is bench_runtime, on the machines that have it).
//   runtime_ratio [POINTS] [REPEATS]    (default 16384 points, 7 repeats; medians printed)
#include "probe_builders.h"

#include <nimbus/core/random.h>
#include <nimbus/runtime/probe_volume.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

using namespace nimbus;

int main(int argc, char** argv) {
    const std::size_t n = argc > 1 ? std::size_t(std::strtoul(argv[1], nullptr, 10)) : 16384;
    const int repeats = argc > 2 ? std::max(1, std::atoi(argv[2])) : 7;
    const glm::ivec3 dims(24, 12, 24);
    const runtime::ProbeVolume v(test::syntheticField(3, dims, 1));
    // A coherent raster over a plane through the lattice, as a screen of receivers is.
    std::vector<float> px(n), py(n), pz(n), nx(n, 0.0f), ny(n, 1.0f), nz(n, 0.0f), r(n), g(n), b(n);
    const glm::vec3 lo = glm::vec3(v.field().layout.origin), ext = float(v.field().layout.spacing) * glm::vec3(dims - 1);
    const std::size_t side = std::max<std::size_t>(1, std::size_t(std::sqrt(double(n))));
    for (std::size_t i = 0; i < n; ++i) {
        px[i] = lo.x + ext.x * float(i % side) / float(side);
        py[i] = lo.y + 0.5f * ext.y;
        pz[i] = lo.z + ext.z * float(i / side) / float(side);
    }
    using Clock = std::chrono::steady_clock;
    std::vector<double> batch, scalar;
    float sink = 0.0f;
    for (int k = 0; k < repeats; ++k) {
        auto t0 = Clock::now();
        v.irradianceBatch(px, py, pz, nx, ny, nz, r, g, b);
        batch.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
        sink += r[n / 2];
        t0 = Clock::now();
        for (std::size_t i = 0; i < n; ++i) sink += v.irradianceScalar({px[i], py[i], pz[i]}, {nx[i], ny[i], nz[i]}).x;
        scalar.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
    }
    std::nth_element(batch.begin(), batch.begin() + repeats / 2, batch.end());
    std::nth_element(scalar.begin(), scalar.begin() + repeats / 2, scalar.end());
    const double tb = batch[std::size_t(repeats / 2)], ts = scalar[std::size_t(repeats / 2)];
    std::printf("runtime_ratio: %zu points, order 3, leak-aware with gradients: batch %.2f M/s, scalar %.2f M/s, ratio %.2f (check %g)\n", n,
                double(n) / tb * 1e-6, double(n) / ts * 1e-6, ts / tb, double(sink));
    return 0;
}
