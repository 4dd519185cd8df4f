// The transfer of a unit sphere at the origin (fields::sphereMesh), for the PRT tests.
#pragma once

#include "scene_builders.h"

#include <nimbus/fields/shapes.h>
#include <nimbus/prt/transfer.h>

namespace nimbus::test {

inline prt::TransferField sphereTransfer(int order, prt::TransferKind kind, glm::dvec3 albedo, int subdivisions = 2) {
    scene::Scene sc;
    sc.materials.push_back(material("object", albedo));
    sc.meshes.push_back(fields::sphereMesh({0, 0, 0}, 1.0, subdivisions));
    const scene::RayTracer tracer(sc);
    prt::TransferOptions o;
    o.order = order;
    o.kind = kind;
    o.directions = 1024;
    return prt::computeTransfer(tracer, o);
}

} // namespace nimbus::test
