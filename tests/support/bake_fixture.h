// Bake options for tests, and the scene setup (scene_fixture.h) the bake tests share.
#pragma once

#include "scene_fixture.h"

#include <nimbus/bake/bake.h>

namespace nimbus::test {

/// Bake options for tests: the spacing, face resolution and bounce limit given, no error
/// points (tests measure error themselves).
inline bake::BakeOptions bakeOptions(double spacing, int cubeRes, int bounces) {
    bake::BakeOptions o;
    o.spacing = spacing;
    o.cubeRes = cubeRes;
    o.bounces = bounces;
    o.errorPoints = 0;
    return o;
}

/// The field of a bake whose report the test does not read.
inline lattice::ProbeField bakeField(const scene::RayTracer& tracer, const bake::BakeOptions& options) {
    bake::BakeReport report;
    return bake::bake(tracer, options, report);
}

} // namespace nimbus::test
