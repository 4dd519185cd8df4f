// Stage: probes inside geometry (nimbus/bake/relocate.h).
#include <nimbus/bake/relocate.h>

#include <nimbus/sh/cubemap.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace nimbus::bake {

Relocation relocate(const scene::RayTracer& tracer, const glm::dvec3& pos, cubemap::Capture c, const cubemap::CaptureOptions& co,
                    double spacing, double backFaceThreshold, const cubemap::SurfaceRadiance* surface) {
    Relocation out;
    out.position = pos;
    if (c.backFaceFraction() <= backFaceThreshold) {
        out.capture = std::move(c);
        return out;
    }
    out.valid = false;
    // Inside geometry: step along the freest direction (the longest front-face or missed ray).
    std::size_t best = 0;
    double bestD = -1.0;
    for (std::size_t t = 0; t < c.distance.size(); ++t)
        if (!c.backFace[t] && double(c.distance[t]) > bestD) bestD = double(c.distance[t]), best = t;
    bool pushThrough = false;
    if (bestD <= 0.0) {
        // Entirely inside a solid: the nearest back face is the way out.
        double nearest = std::numeric_limits<double>::infinity();
        for (std::size_t t = 0; t < c.distance.size(); ++t)
            if (double(c.distance[t]) < nearest) nearest = double(c.distance[t]), best = t;
        if (nearest < 0.5 * spacing) {
            bestD = nearest;
            pushThrough = true;
        }
    }
    if (bestD > 0.0) {
        const int res = co.resolution;
        const int face = int(best / std::size_t(res * res));
        const int j = int((best / std::size_t(res)) % std::size_t(res)), ii = int(best % std::size_t(res));
        const glm::dvec3 dir = sh::cubeTexelDirection(sh::CubeFace(face), ii, j, res);
        const double step = pushThrough ? bestD + 0.05 * spacing : std::min(0.45 * spacing, std::isinf(bestD) ? 0.45 * spacing : 0.5 * bestD);
        const glm::dvec3 moved = pos + step * dir;
        cubemap::Capture c2 = surface ? cubemap::renderCubeMap(tracer, moved, *surface, co) : cubemap::renderCubeMap(tracer, moved, co);
        out.extraRays = c2.rays;
        if (c2.backFaceFraction() <= backFaceThreshold) {
            out.valid = true;
            out.relocated = true;
            out.position = moved;
            out.capture = std::move(c2);
            return out;
        }
    }
    out.capture = std::move(c);
    return out;
}

} // namespace nimbus::bake
