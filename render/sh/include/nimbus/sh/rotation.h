// nimbus/sh/rotation.h — rotating SH expansions.
//
// Meaning. For a rotation R (a proper orthogonal 3×3 matrix, column-vector convention,
// glm::dmat3), ShRotation(R) maps the coefficients of f to those of the rotated function
//     g(ω) = f(Rᵀ ω),
// i.e. whatever f had along direction d, g has along R·d. Each band l transforms by its own
// (2l+1)×(2l+1) orthogonal matrix, built by the Ivanic–Ruedenberg recurrence (J. Phys. Chem.
// 100 (1996) 6342, with the errata of J. Phys. Chem. A 102 (1998) 9099: the corrected u, v,
// w coefficients and the sign of the V term for m < 0). The recurrence is stated for real SH
// without the Condon–Shortley phase; nimbus's basis has it, so every band matrix is
// conjugated by diag((−1)^m) (Note [Phase] in rotation.cpp).
//
// Thread-safety: an ShRotation is immutable after construction; apply() is const and may
// run concurrently.
#pragma once

#include <nimbus/sh/coeffs.h>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include <span>
#include <vector>

namespace nimbus::sh {

class ShRotation {
public:
    /// Builds the band matrices of bands 0…order−1. Throws InvalidArgument when `rotation`
    /// is not orthonormal with determinant +1 to within 1e-6.
    ShRotation(const glm::dmat3& rotation, int order);

    int order() const { return mOrder; }
    const glm::dmat3& matrix() const { return mRotation; }

    /// Entry (m, n) of band l's matrix, −l ≤ m, n ≤ l.
    double bandEntry(int l, int m, int n) const {
        return mBands[std::size_t(l)][std::size_t((m + l) * (2 * l + 1) + (n + l))];
    }

    /// out = M · in for the first min(order, n) bands; in and out hold n² values (they may
    /// not alias).
    void apply(std::span<const double> in, std::span<double> out) const;
    std::vector<double> apply(std::span<const double> in) const;

    template <typename Tag>
    ShRgb<Tag> apply(const ShRgb<Tag>& in) const {
        ShRgb<Tag> out(in.order());
        applyRgb(in.coefficients(), out.coefficients());
        return out;
    }

private:
    void applyRgb(const std::vector<glm::dvec3>& in, std::vector<glm::dvec3>& out) const;

    int mOrder;
    glm::dmat3 mRotation;
    std::vector<std::vector<double>> mBands; ///< row-major (2l+1)² per band
};

/// Rotations that change with every use (one per query): R = Rz(α) Ry(β) Rz(γ), with
/// Ry(β) = A Rz(β) Aᵀ for the fixed A = Rx(−90°). A rotation about Z turns each pair
/// (m, −m) of a band by mφ — O(n²) — so only A and Aᵀ need band matrices, built once per
/// order: applying costs 2 Σ(2l+1)² + O(n²) multiply-adds with nothing to build, where an
/// ShRotation builds its band matrices first (2.4 µs at order 5; bench_sh). Same meaning as
/// ShRotation(R).apply, to 1e-12 (tests).
using nimbus::kMaxZyzOrder; // nimbus/core/limits.h
inline constexpr int kMaxZyzCoefficients = kMaxZyzOrder * kMaxZyzOrder;

class ZyzRotator {
public:
    /// Orders 1 to kMaxZyzOrder (InvalidArgument otherwise).
    explicit ZyzRotator(int order);
    int order() const { return mOrder; }
    /// out = ShRotation(R) · in for the first `order` bands; in and out hold order² values
    /// (they may not alias). R must be a proper rotation (not checked here).
    void apply(const glm::dmat3& rotation, std::span<const double> in, std::span<double> out) const;

private:
    int mOrder;
    ShRotation mA, mAt;
};

/// Rotation of a zonal harmonic (a function symmetric about +Z with coefficients
/// zonal[l] of Y_l,0) so that its axis points along `axis`: c_l,m = √(4π/(2l+1)) zonal[l]
/// Y_l,m(axis). O(n²), far cheaper than a general rotation. `out` holds zonal.size()² values.
void rotateZonal(std::span<const double> zonal, const glm::dvec3& axis, std::span<double> out);
std::vector<double> rotateZonal(std::span<const double> zonal, const glm::dvec3& axis);

/// SH of a uniform disc of angular radius α > 0 around `axis` whose irradiance on a surface
/// facing it is 1: radiance 1/(π sin²α) over the cap (closed-form zonal harmonics, rotated).
/// α = 0 gives the delta Y_i(axis). Scale by the irradiance (a sun, a distant lamp).
std::vector<double> discSH(int order, const glm::dvec3& axis, double angularRadius);

/// Rotation matrix of `angle` radians about `axis` (right-handed).
glm::dmat3 rotationAboutAxis(const glm::dvec3& axis, double angle);

} // namespace nimbus::sh
