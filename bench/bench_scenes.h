// The bundled scenes the bake and render benchmarks run on, loaded once per program:
// 0 the Cornell box (30 triangles), 1 the level (the FZK-Haus, 35k triangles; needs Debian's
// assimp-testmodels, and benchmarks on it are skipped with a message without it).
#pragma once

#include <nimbus/scene/ray_tracer.h>
#include <nimbus/scene/scene.h>

#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>

namespace nimbus::bench {

inline const std::filesystem::path kSource = NIMBUS_SOURCE_DIR;

struct BundledScene {
    scene::Scene scene;
    std::unique_ptr<scene::RayTracer> tracer;
};

/// Scene `which` (0 or 1), or nullptr when its data is not installed.
inline const BundledScene* bundledScene(int which) {
    static std::unique_ptr<BundledScene> loaded[2];
    if (!loaded[which]) {
        if (which == 1 && !std::filesystem::exists("/usr/share/assimp/models/IFC/AC14-FZK-Haus.ifc")) return nullptr;
        auto x = std::make_unique<BundledScene>();
        x->scene = scene::loadScene(kSource / (which == 0 ? "scenes/cornell_box/cornell_box.json" : "scenes/level/level.json"));
        x->tracer = std::make_unique<scene::RayTracer>(x->scene);
        loaded[which] = std::move(x);
    }
    return loaded[which].get();
}

/// The scene of a benchmark whose second argument picks it; skips the benchmark when absent.
inline const BundledScene* sceneOf(benchmark::State& state) {
    const BundledScene* s = bundledScene(int(state.range(1)));
    if (!s) state.SkipWithError("the level needs Debian's assimp-testmodels");
    return s;
}

} // namespace nimbus::bench
