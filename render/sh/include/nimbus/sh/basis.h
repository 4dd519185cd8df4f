// nimbus/sh/basis.h — the real spherical-harmonic basis: indexing, evaluation, batches.
//
// Convention (written once here and in docs/conventions.md, tested in tests/sh):
//   * Real, orthonormal SH over the unit sphere (∫ Y_i Y_j dω = δ_ij) WITH the
//     Condon–Shortley phase, as in Sloan, "Stupid Spherical Harmonics (SH) Tricks" (2008):
//         Y_0,0  =  1/(2√π)
//         Y_1,-1 = −√(3/4π)·y     Y_1,0 = √(3/4π)·z     Y_1,1 = −√(3/4π)·x
//     The basis is a polynomial in the direction's world components (x, y, z); its polar
//     axis is +Z even though nimbus's world is right-handed with +Y up. Nothing depends
//     on the pole except the zonal (m = 0) helpers, which say so.
//   * Coefficient index i = l(l+1) + m for band l ≥ 0 and −l ≤ m ≤ l.
//   * "Order n" means bands 0 … n−1, that is n² coefficients (order 3 = L2 = 9 values).
//
// Directions passed in need not be unit length: every evaluator normalises first and
// rejects the zero vector and non-finite components with nimbus::InvalidArgument.
//
// Thread-safety: every function here is pure and may be called concurrently.
#pragma once

#include <glm/vec3.hpp>

#include <cstddef>
#include <span>
#include <vector>

namespace nimbus::sh {

/// Highest order evalBasisFast() has hard-coded polynomials for (bands 0…4).
inline constexpr int kMaxFastOrder = 5;
/// Highest order the recurrence is tested to (bands 0…31). It works well beyond, but the
/// tests, and therefore the promise, stop here.
inline constexpr int kMaxTestedOrder = 32;

/// Index of (l, m) in a coefficient vector: l(l+1)+m.
constexpr int index(int l, int m) { return l * (l + 1) + m; }
/// Number of coefficients of an order-n expansion: n².
constexpr int coefficientCount(int order) { return order * order; }
/// Band l of coefficient index i (inverse of index()).
int bandOf(int i);

/// Throws InvalidArgument unless 1 ≤ order ≤ maxOrder. `who` names the caller.
void requireOrder(int order, int maxOrder, const char* who);

/// Reference evaluation, in double, of all n² basis functions at direction `dir`, through
/// the normalised associated-Legendre recurrence (no factorials, no trigonometry: the
/// azimuthal factors cos mφ sin^m θ come from a complex-power recurrence in (x, y), so the
/// poles are exact). `out` must hold coefficientCount(order) values.
void evalBasis(int order, const glm::dvec3& dir, std::span<double> out);
std::vector<double> evalBasis(int order, const glm::dvec3& dir);

/// One basis function Y_l,m(dir), by the same recurrence.
double evalBasis(int l, int m, const glm::dvec3& dir);

/// Fast single-precision evaluation with hard-coded polynomials, order ≤ kMaxFastOrder.
/// `dir` must already be unit length (not checked: this is the hot path). Agrees with
/// evalBasis() to within 2e-6 absolute (tests/sh/basis_test.cpp, kFloatVsDouble).
void evalBasisFast(int order, const glm::vec3& dirUnit, std::span<float> out);

/// Batch evaluation: out[k * n² + i] = Y_i(dirs[k]). Uses the hard-coded path for
/// order ≤ kMaxFastOrder and the recurrence (rounded to float) above it. Directions must
/// be unit length for the fast path and are normalised for the recurrence path.
void evalBasisBatch(int order, std::span<const glm::vec3> dirsUnit, std::span<float> out);

/// Sum of c_i Y_i(dir) (the reconstruction of an SH expansion), in double.
double evalSum(int order, std::span<const double> coeffs, const glm::dvec3& dir);

} // namespace nimbus::sh
