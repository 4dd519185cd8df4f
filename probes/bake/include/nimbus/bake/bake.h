// nimbus/bake/bake.h — the level lighting bake: a lattice of SH irradiance probes captured by
// ray-cast cube maps, with progressive radiosity, probe validity, gradients and leak data.
//
// bake() is a short driver over named stages, each with its own header (docs/bake.md and
// docs/architecture.md describe them in this order):
//
//   1. bakeDomain, planLattice       lattice_plan.h   where the probes go
//   2. allocateBricks, estimateMemory lattice_plan.h  which bricks exist; refuse above maxMemory
//   3. capturePass (pass 0)          capture_pass.h   direct light, relocate.h, leak statistics,
//                                    light_layers.h   runtime lights' visibility
//   4. capturePass (passes ≥ 1)      capture_pass.h   bounces until the residual < tolerance
//   5. composeProbes, dilate         dilate.h         the output SH; invalid probes filled
//   6. latticeGradients / captureGradients  gradients.h   only when asked
//   7. refineLevels                  refine.h         finer levels where the measured error is high
//   8. makeErrorPoints, estimateError error_estimate.h the error against the reference
//
// Parallelism and determinism: probes are independent within a pass and run on TBB; every
// per-probe result lands in its own slot and every reduction runs in probe order, so the same
// inputs and seed give bit-identical output for any thread count. The same holds on any
// number of processes (BakeOptions::distribution, distribution.h), and for a bake resumed
// from its checkpoint (BakeOptions::checkpoint, checkpoint.h: each pass's state, and each
// later shared stage's results).
//
// Thread-safety: bake() is reentrant; it uses the caller's task arena for threads.
#pragma once

#include <nimbus/bake/capture_pass.h>
#include <nimbus/bake/dilate.h>
#include <nimbus/bake/error_estimate.h>
#include <nimbus/bake/gradients.h>
#include <nimbus/bake/lattice_plan.h>
#include <nimbus/bake/light_layers.h>
#include <nimbus/bake/options.h>
#include <nimbus/bake/refine.h>
#include <nimbus/bake/relocate.h>
#include <nimbus/bake/sample.h>
#include <nimbus/lattice/probe_field.h>
#include <nimbus/scene/ray_tracer.h>

namespace nimbus::bake {

/// bakeToTarget's candidate spacings: the bake domain's longest side over these, coarsest
/// first; and the error points each candidate is measured at, at least. Cheaper pilots (8²
/// faces, 32 points) were tried and chose badly: on the level their estimate put 1.125 m at
/// 14% and 0.75 m at 16–24%, where 1,000 points against the reference read 13.7% and 10.6%.
inline constexpr double kSearchDivisions[] = {8.0, 12.0, 16.0, 24.0, 32.0};
inline constexpr int kSearchErrorPoints = 64;
/// The lowest SH order bakeToTarget tries for the bake that met its target (Note [Cheaper
/// representations]): order 1, a single coefficient, has no direction, so a surface and its
/// back read alike.
inline constexpr int kSearchLeastOrder = 2;
/// A cheaper representation must also keep its p95 error within this many times the target:
/// the ratio of the defaults' aim (10% mean, 30% p95). Folding the Cornell box's light into the
/// SH at order 2 read 54% mean, 188% p95; a mean alone could hide such a tail at a looser target.
inline constexpr double kSearchTailRatio = 3.0;

/// Note [Cheaper representations]
/// The spacing search stops at the coarsest bake that meets the target. The same probes may
/// meet it for less: at a lower SH order, or with the runtime lights folded into the SH (no
/// visibility to store, nothing to evaluate per light at runtime). Both are made from the
/// bake without rays for its light (nimbus/bake/representation.h) and measured at the bake's
/// own error points, so each costs a fraction of a second; of the bake and them, the one
/// with the fewest bytes (ProbeField::bytes) that meets the target (and keeps its p95 within
/// kSearchTailRatio times it) is returned, and every
/// one is listed in report.candidates. A bake that misses the target has no cheaper form
/// worth trying: each is an approximation of it.
///
/// With a target error and no spacing (options.targetError > 0, options.spacing 0): bakes at
/// the candidate spacings, coarsest first, each with finer levels (options.levels, 2 when
/// unset) where its measured error exceeds the target, and its error estimated at
/// max(options.errorPoints, kSearchErrorPoints) points; returns the first that meets the
/// target — the coarsest, so the fewest probes — or the lowest-error one when none does (the
/// search also ends at a candidate whose level 0 alone passes maxProbes or maxMemory; only the
/// coarsest's refusal is an error), or the cheapest representation of it that also meets the
/// target (Note [Cheaper representations]). report is the returned field's, with
/// report.candidates listing what was tried. Otherwise bake().
lattice::ProbeField bakeToTarget(const scene::RayTracer& tracer, const BakeOptions& options, BakeReport& report,
                                 const Progress& progress = {});

/// Bakes the tracer's scene. Throws InvalidArgument naming the BakeOptions field that is out
/// of range, and Error when the memory estimate exceeds `options.maxMemory`.
lattice::ProbeField bake(const scene::RayTracer& tracer, const BakeOptions& options, BakeReport& report,
                         const Progress& progress = {});

} // namespace nimbus::bake
