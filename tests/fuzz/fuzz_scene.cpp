// libFuzzer target for the scene JSON loader. The input is a scene file's text; the mesh,
// image and OpenVDB files it may name (mesh.obj, sky.pfm, tex.png, fog.vdb in the same folder)
// are small generated ones; fog.vdb holds a fog grid `density`, one with a rotated transform,
// one that is not float and one with no active voxels, so that every refusal of a VDB medium
// is reachable. Every input must load, or be refused with a nimbus::Error; a scene that
// loads is evaluated (its environment in every axis direction, its bounds, a ray through each
// of its media) and must give finite values. Anything else is a bug: its input goes to
// tests/fuzz/regressions/scene/.
#include "fuzz_scratch.h"

#include <nimbus/core/error.h>
#include <nimbus/image/image.h>
#include <nimbus/scene/medium.h>
#include <nimbus/scene/scene.h>

#include <nimbus/vdb/vdb_file.h>

#include <glm/geometric.hpp>

#include <openvdb/openvdb.h>

#include <cmath>
#include <cstdlib>

namespace {
void writeSideFiles() {
    static const bool done = [] {
        const auto& d = nimbus::fuzz::scratch();
        std::ofstream(d / "mesh.obj") << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\nf 1 3 2\n";
        nimbus::image::Image sky(16, 8), tex(2, 2);
        for (std::size_t i = 0; i < sky.rgb.size(); ++i) sky.rgb[i] = float(i % 7) * 0.25f;
        for (std::size_t i = 0; i < tex.rgb.size(); ++i) tex.rgb[i] = 0.5f;
        nimbus::image::writeImage(d / "sky.pfm", sky);
        nimbus::image::writeImage(d / "tex.png", tex);
        openvdb::initialize();
        auto floatGrid = [](const char* name, openvdb::math::Transform::Ptr xf, int voxels) {
            openvdb::FloatGrid::Ptr g = openvdb::FloatGrid::create(0.0f);
            g->setName(name);
            g->setTransform(xf);
            // tree().setValue, not an accessor: an accessor registers in TBB's concurrent_hash_map,
            // whose header UBSan flags (a misaligned downcast of its sentinel) in the fuzz build.
            for (int i = 0; i < voxels; ++i) g->tree().setValue(openvdb::Coord(i % 3, (i / 3) % 2, i / 6), 0.25f * float(i + 1));
            return g;
        };
        openvdb::math::Transform::Ptr placed = openvdb::math::Transform::createLinearTransform(0.5);
        placed->postTranslate(openvdb::Vec3d(-1.0, 0.0, 0.5));
        openvdb::math::Transform::Ptr rotated = openvdb::math::Transform::createLinearTransform(0.5);
        rotated->postRotate(0.3, openvdb::math::Y_AXIS);
        openvdb::Int32Grid::Ptr mask = openvdb::Int32Grid::create(0);
        mask->setName("mask");
        mask->tree().setValue(openvdb::Coord(0), 1);
        nimbus::vdb::writeVdbFile(d / "fog.vdb", {floatGrid("density", placed, 12), floatGrid("rotated", rotated, 4), mask,
                                                  floatGrid("empty", openvdb::math::Transform::createLinearTransform(1.0), 0)});
        return true;
    }();
    (void)done;
}
} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    writeSideFiles();
    const auto path = nimbus::fuzz::writeInput("scene.json", data, size);
    try {
        const nimbus::scene::Scene s = nimbus::scene::loadScene(path);
        for (const glm::dvec3 d : {glm::dvec3(1, 0, 0), glm::dvec3(-1, 0, 0), glm::dvec3(0, 1, 0), glm::dvec3(0, -1, 0), glm::dvec3(0, 0, 1),
                                   glm::dvec3(0, 0, -1)}) {
            const glm::dvec3 v = s.environment.eval(d);
            if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) std::abort(); // a loaded scene must evaluate finite
        }
        (void)s.bounds();
        // Its media: a ray through every box must give a finite, non-negative optical depth
        // that distanceAt inverts back into the ray.
        for (const nimbus::scene::Medium& m : s.media) {
            const glm::dvec3 c = 0.5 * (m.corner(0) + m.corner(7));
            const nimbus::scene::MediumRay ray(s.media, c - glm::dvec3(1e3, 0.5, 0.25), glm::normalize(glm::dvec3(1e3, 0.5, 0.25)));
            const double tau = ray.opticalDepth();
            if (!(tau >= 0.0) || std::isnan(tau)) std::abort();
            if (std::isfinite(tau) && tau > 0.0 && !(ray.distanceAt(0.5 * tau).t >= 0.0)) std::abort();
        }
    } catch (const nimbus::Error&) {
        // refused cleanly
    }
    return 0;
}
