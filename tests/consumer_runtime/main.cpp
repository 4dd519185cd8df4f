// Links the installed nimbus::runtime and samples a one-probe field: radiance 1 everywhere
// (c_0 = √(4π)) gives E = π along any normal.
#include <nimbus/runtime/probe_volume.h>

#include <cmath>
#include <cstdio>
#include <numbers>

int main() {
    nimbus::lattice::ProbeField f;
    f.order = 3;
    f.layout.dims = {1, 1, 1};
    f.allocate({{0, 0, 0}});
    f.sh[0] = f.sh[1] = f.sh[2] = float(std::sqrt(4 * std::numbers::pi));
    f.flags[0] = nimbus::lattice::kProbeValid;
    const nimbus::runtime::ProbeVolume v(f);
    const float e = v.irradiance({0, 0, 0}, {0, 1, 0}).x;
    std::printf("runtime consumer: E = %.6f (expected pi)\n", double(e));
    return std::abs(double(e) - std::numbers::pi) < 1e-5 ? 0 : 1;
}
