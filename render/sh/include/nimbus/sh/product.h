// nimbus/sh/product.h — the SH triple product (Gaunt coefficients).
//
// The product of two band-limited functions f = Σ a_i Y_i and g = Σ b_j Y_j, projected back
// onto order n, has coefficients c_k = Σ_ij G_ijk a_i b_j with the real Gaunt coefficients
//     G_ijk = ∫ Y_i Y_j Y_k dω.
// G is symmetric in (i, j, k) and sparse (selection rules: |l_i − l_j| ≤ l_k ≤ l_i + l_j,
// l_i + l_j + l_k even, and conditions on m). TripleProduct computes every G_ijk for
// i, j, k < n² by a product Gauss–Legendre × uniform-φ rule that is exact for polynomials
// of degree 3(n−1) on the sphere, so each value is exact up to double rounding (≈1e-16);
// values below 1e-12 — the structural zeros — are dropped, and the rest stored sparse.
// Supported orders: 1 to 12 (order 6 keeps 2,907 of 46,656 entries, 6.2%).
//
// Thread-safety: immutable after construction; multiply() may run concurrently.
#pragma once

#include <nimbus/sh/coeffs.h>

#include <cstdint>
#include <span>
#include <vector>

namespace nimbus::sh {

using nimbus::kMaxProductOrder; // nimbus/core/limits.h

class TripleProduct {
public:
    struct Entry {
        std::uint16_t i, j, k;
        double value;
    };

    explicit TripleProduct(int order);

    int order() const { return mOrder; }
    /// All non-zero G_ijk, ordered by k, then i, then j.
    const std::vector<Entry>& entries() const { return mEntries; }
    /// G_ijk (0 for a structural zero). O(log entries).
    double gaunt(int i, int j, int k) const;

    /// c = proj_n(f · g) for coefficient vectors a, b, c of n² values (c may not alias).
    void multiply(std::span<const double> a, std::span<const double> b, std::span<double> c) const;
    std::vector<double> multiply(std::span<const double> a, std::span<const double> b) const;
    /// The n² × n² matrix T (row-major) with T[k][j] = Σ_i G_ijk a_i: multiplying by f as a
    /// linear operator (what shadow fields apply once per blocker).
    std::vector<double> productMatrix(std::span<const double> a) const;

private:
    int mOrder;
    std::vector<Entry> mEntries;
};

} // namespace nimbus::sh
