// runtime_example — what an engine does with a bake, in one page.
//
//   build/bin/runtime_example out/level.nprobe
//
// Loads a probe file, moves a "dynamic object" along a straight path through the level and
// prints, at each step, the irradiance its top and its side receive. Link nimbus::runtime
// only (find_package(nimbus COMPONENTS runtime)); the library is GLM and the standard library,
// and this example builds with or without exceptions (-fno-exceptions -fno-rtti).
#include <nimbus/runtime/probe_volume.h>

#include <cstdio>

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: runtime_example FILE.nprobe\n");
        return 2;
    }
    // 1. Load once (validated: magic, version, sizes, checksum), without exceptions: the
    //    volume or the message naming the file and what is wrong with it. Queries are const
    //    and thread-safe, so one ProbeVolume serves every thread of the renderer.
    const nimbus::runtime::LoadResult loaded = nimbus::runtime::ProbeVolume::tryLoad(argv[1]);
    if (!loaded) {
        std::fprintf(stderr, "runtime_example: %s\n", loaded.error.c_str());
        return 1;
    }
    const nimbus::runtime::ProbeVolume& probes = *loaded.volume;
    const auto& layout = probes.field().layout;
    const glm::vec3 from = glm::vec3(layout.origin);
    const glm::vec3 to = glm::vec3(layout.position(layout.dims - glm::ivec3(1)));

    // 2. Choose how to sample: gradients on, leak-aware weights for objects near walls.
    nimbus::runtime::SampleOptions options;
    options.leakAware = true;

    // 3. Each frame, per object: irradiance for a normal, or the whole radiance SH for
    //    objects that shade with their own transfer (PRT, glossy).
    std::printf("step  position (m)              E(up) r g b [W/m^2]              E(+x) r g b\n");
    for (int step = 0; step <= 10; ++step) {
        const glm::vec3 p = from + (to - from) * (float(step) / 10.0f);
        const glm::vec3 up = probes.irradiance(p, {0, 1, 0}, options);
        const glm::vec3 side = probes.irradiance(p, {1, 0, 0}, options);
        std::printf("%4d  (%6.2f %6.2f %6.2f)  %9.3f %9.3f %9.3f   %9.3f %9.3f %9.3f\n", step, double(p.x), double(p.y), double(p.z),
                    double(up.x), double(up.y), double(up.z), double(side.x), double(side.y), double(side.z));
    }
    return 0;
}
