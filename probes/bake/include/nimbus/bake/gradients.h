// nimbus/bake/gradients.h — stage: per-probe spatial gradients of the radiance SH
// (`BakeOptions::gradients`), stored as ∂/∂x, ∂/∂y, ∂/∂z of every RGB coefficient [per m].
//
//   lattice  central differences between neighbouring probes (one-sided at the lattice's
//            edge and next to unusable probes)
//   capture  the translational gradient from each probe's own cube map and hit distances
//            (Annen et al. 2004; Note [Capture gradient] in docs/bake.md), plus central
//            differences of the delta lights' closed-form SH
//
// Either kind is then kept only in the bricks where it measurably lowers the error
// (keepGradientsWhereTheyHelp, Note [Gradient keep]; BakeOptions::measuredGradients).
//
// Thread-safety: latticeGradients is serial; captureGradients and keepGradientsWhereTheyHelp
// run on the caller's arena.
#pragma once

#include <nimbus/bake/capture_pass.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/lattice/probe_field.h>

#include <cstddef>
#include <vector>

namespace nimbus::bake {

/// Lattice gradients of `probes` from the field's (already dilated) SH.
void latticeGradients(lattice::ProbeField& field, const std::vector<std::size_t>& probes);

/// The gradient of the radiance SH projected from one capture, with respect to the capture
/// point, from its texels alone (surfaces seen, not the environment, which has no parallax).
/// The capture must record distances, back faces and normals (CaptureOptions::recordNormals).
/// Returns n² × 3 vectors: [coefficient · 3 + channel] → (∂x, ∂y, ∂z). Without
/// `areaLightTexels`, texels' area-light radiance (Capture::lightRed…, which the capture must
/// then separate) is left out: what a bake with runtime area lights does, whose SH has none.
std::vector<glm::dvec3> captureTexelGradient(const cubemap::Capture& capture, int order, int resolution, bool areaLightTexels = true);

/// Adds the gradient of cubemap::analyticLightsSH at `pointWS` by central differences of step
/// `h` [m] to `gradient` (the layout of captureTexelGradient).
void addDeltaLightGradient(const scene::RayTracer& tracer, const glm::dvec3& pointWS, int order, double h,
                           std::vector<glm::dvec3>& gradient);

/// Capture gradients of every valid probe, captured with `bounce` (the last pass's lighting);
/// reported as one more pass numbered `pass`. Shared among the bake's ranks, and kept in its
/// checkpoint, as the stage "capture gradients" (its share into `share` when given).
PassReport captureGradients(const CaptureContext& ctx, const cubemap::SurfaceRadiance& bounce, int pass, double residual,
                            lattice::ProbeField& field, StageShare* share = nullptr);

/// Note [Gradient keep] (gradients.cpp): zeroes the gradients of every brick of `field` (level
/// 0, gradients computed) where captures at random points in its cells, gathering from
/// `gather`, do not show them lowering the error; drops them from a field where no brick
/// keeps them. Deterministic: the points are seeded per brick.
BakeReport::GradientKeep keepGradientsWhereTheyHelp(const CaptureContext& ctx, const lattice::ProbeField& gather, lattice::ProbeField& field);

} // namespace nimbus::bake
