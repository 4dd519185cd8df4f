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
// inputs and seed give bit-identical output for any thread count.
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

/// The pilot bakes of bakeToTarget: kPilotCubeRes² faces (a quarter of the default's rays),
/// the bake's own bounces, and kPilotErrorPoints points of kPilotErrorSamples reference
/// samples each. The face resolution barely moves the error (two rooms at 0.675 m with
/// levels: 9.2% at 8², 9.8% at 16²; the area lights are sampled, not taken from texels) where
/// the bounces do (29% with 2 bounces), so the pilot keeps them.
inline constexpr int kPilotCubeRes = 8;
inline constexpr int kPilotErrorPoints = 32;
inline constexpr std::uint64_t kPilotErrorSamples = 1024;
/// The candidate spacings: the bake domain's longest side over these, coarsest first.
inline constexpr double kPilotDivisions[] = {8.0, 12.0, 16.0, 24.0, 32.0};

/// With a target error and no spacing (options.targetError > 0, options.spacing 0): pilot
/// bakes at the candidate spacings, coarsest first, each with finer levels (options.levels, 2
/// when unset) where its measured error exceeds the target; the first whose pilot error
/// estimate meets the target — the coarsest, so the fewest probes — is baked in full (the
/// lowest-error candidate when none does, or when the next one's level 0 alone passes
/// maxProbes). report.candidates lists what was tried. Otherwise the same as bake().
lattice::ProbeField bakeToTarget(const scene::RayTracer& tracer, const BakeOptions& options, BakeReport& report,
                                 const Progress& progress = {});

/// Bakes the tracer's scene. Throws InvalidArgument naming the BakeOptions field that is out
/// of range, and Error when the memory estimate exceeds `options.maxMemory`.
lattice::ProbeField bake(const scene::RayTracer& tracer, const BakeOptions& options, BakeReport& report,
                         const Progress& progress = {});

} // namespace nimbus::bake
