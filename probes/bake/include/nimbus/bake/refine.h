// nimbus/bake/refine.h — stage: finer levels where the lattice interpolates badly, decided by
// measured error (docs/bake.md, "Levels").
//
// After the radiosity passes have converged on level 0, each level k = 1, 2, … of
// BakeOptions::levels is built from level k − 1:
//   1. Every candidate cell of level k − 1 (level 0: every cell with its 8 corners allocated,
//      and the half cells between its outermost probes and the faces of its cells, which the
//      finer levels span: Note [Levels to the domain's faces] in nimbus/lattice/probe_field.h;
//      later: the cells level k − 1 refined) is captured at its centre, as one more radiosity
//      pass would capture a probe there (captureProbe: lights and the last pass's probes).
//   2. Its error is the relative irradiance error, along ±X, ±Y, ±Z, of what the field so far
//      interpolates there (the runtime's default sampling: leak-aware, with the runtime
//      lights) against that capture (with each runtime light's visibility at the centre),
//      floored at 10% of the candidates' mean irradiance — the bake report's measure — or,
//      if larger, the same error of the corners' first-order (central-difference)
//      extrapolation to the centre (Note [Refinement indicator], refine.cpp).
//   3. Cells whose error exceeds BakeOptions::targetError are refined, worst first, while the
//      budgets allow: the probes within BakeOptions::maxProbes, the bake's memory estimate
//      plus every level's arrays within BakeOptions::maxMemory, and the bake's time plus the
//      new captures (at the level's measured seconds per capture) within
//      BakeOptions::timeBudget. A refined cell becomes 8 cells of level k
//      (spacing / 2^k): its 27 probes are its 8 corners (copied from level k − 1), its centre
//      (the capture of step 1) and 18 new captures shared with refined neighbours. A half cell
//      becomes 4 (one across its half), all its probes on the domain's face captured, its
//      centre (between level 1's probes) measured only.
//   4. Invalid probes are dilated within the level (else filled from level k − 1), and the
//      probes on faces shared with unrefined cells take level k − 1's trilinear value there
//      from the probes of level k − 1 they see (Note [Boundary probes] in
//      nimbus/lattice/probe_field.h), so that the trilinear field is continuous across the
//      boundary (no seams) wherever no wall crosses it.
// Refinement stops early at a level where no cell needs it, and after the level where the
// budget ran out.
//
// Determinism: captures are seeded per probe (its level and lattice index) and land in their
// own slots; cells are ordered by (error, index); results do not depend on the thread count.
//
// Thread-safety: reentrant; captures run on the caller's task arena.
#pragma once

#include <nimbus/bake/capture_pass.h>
#include <nimbus/bake/options.h>
#include <nimbus/lattice/probe_field.h>

namespace nimbus::bake {

/// Adds up to `ctx.options.levels` finer levels to `field` (level 0 baked, dilated and with
/// its gradients), one LevelReport each into `report.levels`; adds their rays to report.rays.
/// `elapsedSeconds` is what the bake has spent before (for BakeOptions::timeBudget).
void refineLevels(const CaptureContext& ctx, const RadiosityState& state, lattice::ProbeField& field, BakeReport& report,
                  double elapsedSeconds);

} // namespace nimbus::bake
