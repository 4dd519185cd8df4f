// Small scenes built in code for the analytic tests.
#pragma once

#include <nimbus/scene/scene.h>

#include <glm/vec3.hpp>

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

} // namespace nimbus::test
