// nimbus/bake/relocate.h — stage: probes inside geometry (pass 0).
//
// A probe whose capture meets back faces on more than the threshold's share of texels is
// inside geometry. It moves along its freest direction (the longest front-face or missed
// ray, by half that distance, up to 0.45 × spacing) and is captured again there. If that
// capture is still inside, or it sees nothing but back faces, it moves instead through the
// nearest back face when that is within half a spacing (by its distance plus 5% of the
// spacing: a probe on a wall's plane, at distance 0, by the 5%) and is captured there. If
// that capture is inside too, the probe is invalid (dilation fills it later). The second move
// keeps the probes of walls and slabs, whose freest direction usually runs along them
// (docs/bake.md, "Validity, relocation, dilation").
//
// Thread-safety: reentrant (one probe per call).
#pragma once

#include <nimbus/cubemap/capture.h>
#include <nimbus/scene/ray_tracer.h>

#include <cstdint>

namespace nimbus::bake {

struct Relocation {
    bool valid = true;       ///< the probe's final capture is outside geometry
    bool relocated = false;  ///< it was captured again at `position`
    glm::dvec3 position{0.0}; ///< where the returned capture was taken [m, world space]
    cubemap::Capture capture; ///< the capture to use (the original unless relocated)
    std::uint64_t extraRays = 0; ///< rays of the moved captures, whether or not one was kept
};

/// Tests `capture` (taken at `positionWS` with `options`, and `surface` when not null) and, if
/// it is inside geometry, tries up to two moves, captured the same way. `spacing` [m] bounds the step.
Relocation relocate(const scene::RayTracer& tracer, const glm::dvec3& positionWS, cubemap::Capture capture,
                    const cubemap::CaptureOptions& options, double spacing, double backFaceThreshold,
                    const cubemap::SurfaceRadiance* surface = nullptr);

} // namespace nimbus::bake
