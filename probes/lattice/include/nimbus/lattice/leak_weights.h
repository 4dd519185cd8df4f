// nimbus/lattice/leak_weights.h — the constants of leak-aware (DDGI-style) probe weights,
// shared by the bake's reference sampler (nimbus/bake/sample.h, double) and the runtime
// library's kernels (nimbus/runtime/probe_volume.h, float).
//
// The weight of probe i for a point x with normal n, before the trilinear weight
// (Majercik et al. 2019, "Dynamic Diffuse Global Illumination with Ray-Traced Irradiance
// Fields"), with d = x − p_i, r = |d|, ω = d / r and the probe's hit-distance mean μ and
// mean square μ₂ in the distance bin of ω (probe_field.h):
//
//     normal term      w_n = ((1 − ω·n̂) / 2)² + kLeakWrapBias            (when n ≠ 0)
//     visibility       σ² = max(μ₂ − μ², kLeakVarianceFloor · spacing²)
//                      w_v = max((σ² / (σ² + (r − μ)²))^kLeakChebyshevPower,
//                                kLeakChebyshevFloor)                      (when r > μ)
//     total            w = max(w_trilinear · w_n · w_v, kLeakWeightFloor)
//     runtime lights   w = max(w_trilinear · w_v, kLeakWeightFloor)     (Note [Light weights])
//
// A probe nearer the point than kLeakCoincident · spacing sits at it: ω is rounding noise,
// so neither term applies. Both samplers apply the terms in this order, so that the float
// kernel and the double sampler agree to rounding.
//
// Note [Light weights]
// The runtime lights' visibility and shadow-edge distances (lattice/runtime_light.h) are
// blended with max(w_trilinear · w_v, kLeakWeightFloor), normalised: the weights above
// without the normal term. The normal term is about radiance: a probe behind the surface
// sees the other hemisphere. A shadow-edge distance is geometry, the signed distance from a
// probe to the edge of the light's shadow, and a point's own distance is the trilinear blend
// of its corners'; weighting it towards the corners in front of the normal moves the edge.
// A point 20 cm below a sun shadow's edge on the level (its corners 6 cm lit above, 15 cm
// shadowed below) read 0.67 lit with the normal term, for 404 W/m² against the reference's
// 101, and 0 without it. Visibility w_v stays: a probe across a wall has another shadow.
// On the level's default bake this takes the error at its 256 points from 10.1% to 9.0%
// (docs/benchmarks.md, "Probes in walls, boundary probes and light weights").
#pragma once

namespace nimbus::lattice {

/// Added to the squared wrapped cosine: a probe behind the surface keeps some weight.
inline constexpr double kLeakWrapBias = 0.2;
/// Floor of the hit-distance variance, in units of spacing²: a probe whose every ray in a bin
/// hit at one distance still passes points a little beyond it.
inline constexpr double kLeakVarianceFloor = 1e-4;
/// Power of Chebyshev's one-sided bound (DDGI uses 3: sharper occlusion edges).
inline constexpr int kLeakChebyshevPower = 3;
/// Floor of the visibility term: a fully occluded probe still counts a little, so that a
/// point every probe is occluded from is not left black.
inline constexpr double kLeakChebyshevFloor = 1e-4;
/// Floor of a usable probe's total weight (keeps the normalisation finite).
inline constexpr double kLeakWeightFloor = 1e-8;
/// Distance below which probe and point coincide, in units of spacing.
inline constexpr double kLeakCoincident = 1e-3;

/// x^kLeakChebyshevPower, multiplied out (the samplers' bit patterns depend on the order).
template <typename T>
constexpr T leakChebyshevPower(T x) {
    static_assert(kLeakChebyshevPower == 3, "leakChebyshevPower multiplies out the power 3");
    return x * x * x;
}

} // namespace nimbus::lattice
