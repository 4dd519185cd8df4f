// Small scenes built in code for the analytic tests.
#pragma once

#include <nimbus/core/constants.h>
#include <nimbus/scene/scene.h>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <algorithm>
#include <cstdint>
#include <memory>

namespace nimbus::test {

/// An axis-aligned box as a Mesh (12 triangles); `inward` flips the faces to point inside.
inline scene::Mesh boxMesh(const glm::dvec3& lo, const glm::dvec3& hi, bool inward, std::uint32_t material) {
    scene::Mesh m;
    m.name = "box";
    const glm::dvec3 v[8] = {{lo.x, lo.y, lo.z}, {hi.x, lo.y, lo.z}, {hi.x, hi.y, lo.z}, {lo.x, hi.y, lo.z},
                             {lo.x, lo.y, hi.z}, {hi.x, lo.y, hi.z}, {hi.x, hi.y, hi.z}, {lo.x, hi.y, hi.z}};
    for (const auto& p : v) m.positions.emplace_back(p);
    const unsigned quads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 4, 7, 3}, {1, 2, 6, 5}, {0, 1, 5, 4}, {3, 7, 6, 2}};
    for (const auto& q : quads) {
        if (inward) {
            m.triangles.emplace_back(q[0], q[2], q[1]);
            m.triangles.emplace_back(q[0], q[3], q[2]);
        } else {
            m.triangles.emplace_back(q[0], q[1], q[2]);
            m.triangles.emplace_back(q[0], q[2], q[3]);
        }
    }
    m.materials.assign(m.triangles.size(), material);
    return m;
}

inline scene::Material material(const char* name, glm::dvec3 albedo, glm::dvec3 emission = glm::dvec3(0.0)) {
    scene::Material m;
    m.name = name;
    m.albedo = albedo;
    m.emission = emission;
    return m;
}

/// A closed furnace box [−1, 1]³ facing inwards with uniform albedo ρ and emission Le.
inline scene::Scene furnace(double rho, double le) {
    scene::Scene s;
    s.materials.push_back(material("wall", glm::dvec3(rho), glm::dvec3(le)));
    s.meshes.push_back(boxMesh(glm::dvec3(-1), glm::dvec3(1), true, 0));
    return s;
}

// A 6 m floor slab with a table (a 1.6 m square top, 1 m up) and three runtime lights: a
// point lamp above the table, a spot aimed at the floor beside it and a low sun. `albedo` 0
// makes every surface black, so the only light anywhere is the lights' direct light.
inline scene::Scene tableScene(double albedo, bool runtime) {
    scene::Scene s;
    s.materials.push_back(material("grey", glm::dvec3(albedo)));
    s.meshes.push_back(boxMesh({-1, -0.1, -1}, {5, 0, 5}, false, 0));
    s.meshes.push_back(boxMesh({1.2, 1.0, 1.2}, {2.8, 1.2, 2.8}, false, 0));
    scene::Light lamp;
    lamp.type = scene::LightType::Point;
    lamp.name = "lamp";
    lamp.position = {2.0, 2.6, 2.0};
    lamp.intensity = {20.0, 16.0, 12.0};
    scene::Light spot;
    spot.type = scene::LightType::Spot;
    spot.name = "spot";
    spot.position = {3.6, 2.8, 0.6};
    spot.direction = glm::normalize(glm::dvec3(0.2, -1.0, 0.3));
    spot.intensity = {30.0, 30.0, 30.0};
    spot.innerAngle = 20.0 * kDegrees;
    spot.outerAngle = 35.0 * kDegrees;
    scene::Light sun;
    sun.type = scene::LightType::Directional;
    sun.name = "sun";
    sun.direction = glm::normalize(glm::dvec3(0.5, -1.0, 0.25));
    sun.irradiance = {3.0, 3.0, 2.5};
    for (scene::Light* l : {&lamp, &spot, &sun}) {
        l->runtime = runtime;
        s.lights.push_back(*l);
    }
    scene::Bounds box;
    box.extend({0.0, 0.05, 0.0});
    box.extend({4.0, 3.0, 4.0});
    s.probeVolumes.push_back(box);
    return s;
}

// A 5 × 4 × 3 grid of random extinctions, a fifth of them zero, at an odd origin and spacing.
inline scene::Medium randomGridMedium(std::uint64_t seed) {
    auto grid = std::make_shared<scene::MediumGrid>();
    grid->dims = {5, 4, 3};
    grid->lo = {-1.0, 0.5, 2.0};
    grid->voxelSize = 0.3;
    std::uint64_t s = seed;
    for (int i = 0; i < 60; ++i) {
        s = s * 6364136223846793005ull + 1442695040888963407ull;
        const double u = double(s >> 11) / 9007199254740992.0;
        grid->sigma.push_back(u < 0.2 ? 0.0f : float(3.0 * u));
    }
    scene::Medium m;
    m.lo = grid->lo;
    m.hi = grid->lo + grid->voxelSize * glm::dvec3(grid->dims);
    m.density = *std::max_element(grid->sigma.begin(), grid->sigma.end());
    m.albedo = glm::dvec3(0.7);
    m.grid = std::move(grid);
    return m;
}


} // namespace nimbus::test
