// A scene and its ray tracer, built together: the setup most render and bake tests share.
#pragma once

#include <nimbus/scene/ray_tracer.h>
#include <nimbus/scene/scene.h>

#include <filesystem>
#include <string>
#include <utility>

namespace nimbus::test {

/// A scene and its ray tracer (which refers to it, so the pair stays in place).
struct TracedScene {
    scene::Scene scene;
    scene::RayTracer tracer;

    /// A bundled scene by name: scenes/NAME/NAME.json of the source tree.
    explicit TracedScene(const std::string& bundled)
        : scene(scene::loadScene(std::filesystem::path(NIMBUS_SOURCE_DIR) / "scenes" / bundled / (bundled + ".json"))), tracer(scene) {}
    explicit TracedScene(scene::Scene s) : scene(std::move(s)), tracer(scene) {}
    TracedScene(const TracedScene&) = delete;
    TracedScene& operator=(const TracedScene&) = delete;
};

} // namespace nimbus::test
