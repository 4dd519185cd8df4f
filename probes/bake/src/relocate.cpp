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
    const int res = co.resolution;
    const auto texelDirection = [res](std::size_t t) {
        const int face = int(t / std::size_t(res * res));
        const int j = int((t / std::size_t(res)) % std::size_t(res)), ii = int(t % std::size_t(res));
        return sh::cubeTexelDirection(sh::CubeFace(face), ii, j, res);
    };
    const auto tryAt = [&](const glm::dvec3& moved) {
        cubemap::Capture c2 = surface ? cubemap::renderCubeMap(tracer, moved, *surface, co) : cubemap::renderCubeMap(tracer, moved, co);
        out.extraRays += c2.rays;
        if (c2.backFaceFraction() > backFaceThreshold) return false;
        out.valid = true;
        out.relocated = true;
        out.position = moved;
        out.capture = std::move(c2);
        return true;
    };
    // 1. Along the freest direction (the longest front-face or missed ray).
    std::size_t freest = 0;
    double freeD = -1.0;
    for (std::size_t t = 0; t < c.distance.size(); ++t)
        if (!c.backFace[t] && double(c.distance[t]) > freeD) freeD = double(c.distance[t]), freest = t;
    if (freeD > 0.0 && tryAt(pos + std::min(0.45 * spacing, std::isinf(freeD) ? 0.45 * spacing : 0.5 * freeD) * texelDirection(freest)))
        return out;
    // 2. Through the nearest back face, when it is within half a spacing: the probe is in a
    // wall, a slab or a piece of furniture, and that face is the nearest way out of it.
    std::size_t nearest = 0;
    double nearD = std::numeric_limits<double>::infinity();
    for (std::size_t t = 0; t < c.distance.size(); ++t)
        if (c.backFace[t] && double(c.distance[t]) < nearD) nearD = double(c.distance[t]), nearest = t;
    if (nearD < 0.5 * spacing && tryAt(pos + (nearD + 0.05 * spacing) * texelDirection(nearest))) return out;
    out.capture = std::move(c);
    return out;
}

} // namespace nimbus::bake
