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

#include <nimbus/core/limits.h>

#include <glm/vec3.hpp>

#include <cstddef>
#include <span>
#include <vector>

namespace nimbus::sh {

/// Highest order evalBasisFast() has hard-coded polynomials for (bands 0…4).
inline constexpr int kMaxFastOrder = 5;
/// Highest order the recurrence is tested to (bands 0…31). It works well beyond, but the
/// tests, and therefore the promise, stop here.
inline constexpr int kMaxTestedOrder = kMaxTestedShOrder; // nimbus/core/limits.h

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

// Note [Hard-coded polynomials]
// Bands 0…4 written out as polynomials in (x, y, z), with the constants of the recurrence
// (Condon–Shortley phase: odd m carries a minus sign). tests/sh/basis_test.cpp checks every
// one against evalBasis() over thousands of directions. A template so that the same
// polynomials serve one float direction and SIMD lanes of directions (T is float or a GCC
// vector of floats: anything with +, −, × and scalar float operands).
template <class T>
inline void basisPolynomials(int order, const T& x, const T& y, const T& z, T* out) {
    out[0] = T{} + 0.282094791773878f;
    if (order <= 1) return;
    out[1] = -0.488602511902920f * y;
    out[2] = 0.488602511902920f * z;
    out[3] = -0.488602511902920f * x;
    if (order <= 2) return;
    const T x2 = x * x, y2 = y * y, z2 = z * z;
    out[4] = 1.092548430592079f * x * y;
    out[5] = -1.092548430592079f * y * z;
    out[6] = 0.315391565252520f * (3.0f * z2 - 1.0f);
    out[7] = -1.092548430592079f * x * z;
    out[8] = 0.546274215296040f * (x2 - y2);
    if (order <= 3) return;
    out[9] = -0.590043589926644f * y * (3.0f * x2 - y2);
    out[10] = 2.890611442640554f * x * y * z;
    out[11] = -0.457045799464466f * y * (5.0f * z2 - 1.0f);
    out[12] = 0.373176332590115f * z * (5.0f * z2 - 3.0f);
    out[13] = -0.457045799464466f * x * (5.0f * z2 - 1.0f);
    out[14] = 1.445305721320277f * z * (x2 - y2);
    out[15] = -0.590043589926644f * x * (x2 - 3.0f * y2);
    if (order <= 4) return;
    out[16] = 2.503342941796705f * x * y * (x2 - y2);
    out[17] = -1.770130769779931f * y * z * (3.0f * x2 - y2);
    out[18] = 0.946174695757560f * x * y * (7.0f * z2 - 1.0f);
    out[19] = -0.669046543557289f * y * z * (7.0f * z2 - 3.0f);
    out[20] = 0.105785546915204f * (35.0f * z2 * z2 - 30.0f * z2 + 3.0f);
    out[21] = -0.669046543557289f * x * z * (7.0f * z2 - 3.0f);
    out[22] = 0.473087347878780f * (x2 - y2) * (7.0f * z2 - 1.0f);
    out[23] = -1.770130769779931f * x * z * (x2 - 3.0f * y2);
    out[24] = 0.625835735449176f * (x2 * (x2 - 3.0f * y2) - y2 * (3.0f * x2 - y2));
}

/// Batch evaluation: out[k * n² + i] = Y_i(dirs[k]). Uses the hard-coded path for
/// order ≤ kMaxFastOrder and the recurrence (rounded to float) above it. Directions must
/// be unit length for the fast path and are normalised for the recurrence path.
void evalBasisBatch(int order, std::span<const glm::vec3> dirsUnit, std::span<float> out);

/// Sum of c_i Y_i(dir) (the reconstruction of an SH expansion), in double.
double evalSum(int order, std::span<const double> coeffs, const glm::dvec3& dir);

} // namespace nimbus::sh
