// nimbus/core/limits.h — every size limit nimbus enforces, named once per meaning.
//
// A check anywhere in nimbus uses one of these names; a fixed-size buffer that depends on one
// derives its size from it and static_asserts the relation, so raising a limit cannot
// silently overflow a stack array. "Order n" is the SH convention of nimbus/sh/basis.h:
// bands 0 … n−1, n² coefficients.
#pragma once

#include <cstdint>

namespace nimbus {

// ---- The SH core (nimbus::sh)

/// Largest order the SH core evaluates and projects (the recurrence of Note [Recurrence] is
/// stable far beyond it; the limit only keeps n² coefficients addressable).
inline constexpr int kMaxShOrder = 1 << 12;
/// Largest order the test suite checks against closed forms and the peer's vectors; what the
/// command line offers for `sh project`, and the reference path tracer's SH.
inline constexpr int kMaxTestedShOrder = 32;
/// Largest order of a dense per-band rotation (sh::ShRotation; its matrices grow as n³).
inline constexpr int kMaxRotationOrder = 256;
/// Largest order of the Euler-angle rotator (sh::ZyzRotator; stack buffers of n² doubles).
inline constexpr int kMaxZyzOrder = 16;
/// Largest order of triple products (sh::TripleProduct; its Gaunt tensor grows as n⁵).
inline constexpr int kMaxProductOrder = 12;
/// Largest order a probe capture at one point is offered at (`nimbus scene probe`).
inline constexpr int kMaxCaptureOrder = 16;

// ---- Files and the runtime

/// Largest SH order any nimbus file stores: the .nprobe lattice, the cloud transfer grids and
/// the shadow fields. Every loader rejects more, so code that reads files may size its
/// buffers by it.
inline constexpr int kMaxFileOrder = 8;
/// Largest order the runtime library samples: whatever a file may hold.
inline constexpr int kMaxRuntimeOrder = kMaxFileOrder;
/// Coefficients of the runtime's largest order: its stack buffers.
inline constexpr int kMaxRuntimeCoefficients = kMaxRuntimeOrder * kMaxRuntimeOrder;
/// Largest lattice extent of a .nprobe file, probes per axis.
inline constexpr int kMaxLatticeDim = 1 << 14;
/// Most runtime lights (lights with `"bake": "runtime"`) one .nprobe file describes: the
/// per-probe visibility costs 4 bytes per light per probe, and the runtime's per-query stack
/// buffers are sized by it.
inline constexpr int kMaxRuntimeLights = 32;
/// Most finer levels of a multi-resolution .nprobe file (level k has spacing / 2^k).
inline constexpr int kMaxProbeLevels = 3;
/// Longest light name a .nprobe file stores [bytes].
inline constexpr int kMaxLightNameBytes = 256;

// ---- Scenes

/// Largest coordinate [m] of anything a scene places (vertices, lights, probe volumes) and of
/// any point a command queries: Embree and the capture work in float, whose spacing is 1 m
/// at 1e7 m, and beyond float range Embree aborts.
inline constexpr double kMaxSceneCoordinate = 1e7;

/// Largest radiometric value a scene or a command may give: radiance [W·sr⁻¹·m⁻²],
/// intensity [W·sr⁻¹], irradiance [W·m⁻²], emission, lighting SH coefficients, and an
/// environment's scale times its brightest pixel. Every output is float (largest 3.4e38):
/// 1e20 leaves 18 decades for geometry (a point light's 1/r² a nanometre away), for sums
/// over samples and for bounces, and covers the sun's radiance (about 2e7 W·sr⁻¹·m⁻²,
/// 1.6e9 cd/m²) with ten decades to spare. What still overflows is refused at the writer
/// (no file nimbus would not load back is written).
inline constexpr double kMaxRadiometricValue = 1e20;

/// Largest extinction coefficient a scene's medium may have [1/m]: one mean free path per
/// micrometre, a million times a dense fog's, yet a float optical depth across a 1e7 m scene
/// (1e13) still exponentiates to a clean zero.
inline constexpr double kMaxMediumDensity = 1e6;

/// Most voxels of a scene's OpenVDB fog volume once dense: 2²⁷ (512 MiB of float σ_t).
inline constexpr std::size_t kMaxMediumGridVoxels = std::size_t(1) << 27;

static_assert(kMaxRuntimeOrder <= kMaxFileOrder, "the runtime reads every order a file may hold");
static_assert(kMaxFileOrder <= kMaxZyzOrder, "stored SH must be rotatable by sh::ZyzRotator");
static_assert(kMaxFileOrder <= kMaxProductOrder, "shadow fields multiply stored SH");
static_assert(kMaxZyzOrder <= kMaxRotationOrder && kMaxRotationOrder <= kMaxShOrder);
static_assert(kMaxTestedShOrder <= kMaxShOrder && kMaxCaptureOrder <= kMaxTestedShOrder);

} // namespace nimbus
