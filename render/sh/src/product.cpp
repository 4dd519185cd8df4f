#include <nimbus/sh/product.h>

#include <nimbus/core/error.h>
#include <nimbus/sh/projection.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>

namespace nimbus::sh {

TripleProduct::TripleProduct(int order) : mOrder(order) {
    requireOrder(order, kMaxProductOrder, "sh::TripleProduct");
    const int n = coefficientCount(order);
    // Degree of Y_i Y_j Y_k is at most 3(order−1); a rule with `nodes` Gauss points in z is
    // exact to degree 2·nodes − 1 in z and 2·nodes − 1 in φ.
    const int nodes = (3 * (order - 1)) / 2 + 1;
    const SphereQuadrature q = sphereQuadrature(nodes);
    std::vector<double> y(q.dirs.size() * std::size_t(n));
    for (std::size_t p = 0; p < q.dirs.size(); ++p)
        evalBasis(order, q.dirs[p], std::span<double>(y).subspan(p * std::size_t(n), std::size_t(n)));
    constexpr double kStructuralZero = 1e-12;
    // G is symmetric in (i, j, k): compute each unordered triple once (i ≤ j ≤ k) and store
    // all its permutations, so the stored table is exactly symmetric.
    for (int i = 0; i < n; ++i)
        for (int j = i; j < n; ++j)
            for (int k = j; k < n; ++k) {
                // Selection rules first: they are exact and save most of the quadrature.
                const int li = bandOf(i), lj = bandOf(j), lk = bandOf(k);
                if ((li + lj + lk) % 2 != 0 || lk > li + lj || lk < std::abs(li - lj)) continue;
                double g = 0.0;
                for (std::size_t p = 0; p < q.dirs.size(); ++p) {
                    const double* yp = &y[p * std::size_t(n)];
                    g += q.weights[p] * yp[i] * yp[j] * yp[k];
                }
                if (std::abs(g) <= kStructuralZero) continue;
                const int perms[6][3] = {{i, j, k}, {i, k, j}, {j, i, k}, {j, k, i}, {k, i, j}, {k, j, i}};
                for (int a = 0; a < 6; ++a) {
                    bool seen = false;
                    for (int b = 0; b < a; ++b)
                        seen = seen || (perms[b][0] == perms[a][0] && perms[b][1] == perms[a][1] && perms[b][2] == perms[a][2]);
                    if (!seen)
                        mEntries.push_back({std::uint16_t(perms[a][0]), std::uint16_t(perms[a][1]), std::uint16_t(perms[a][2]), g});
                }
            }
    std::sort(mEntries.begin(), mEntries.end(), [](const Entry& a, const Entry& b) {
        return std::tie(a.k, a.i, a.j) < std::tie(b.k, b.i, b.j);
    });
}

double TripleProduct::gaunt(int i, int j, int k) const {
    const auto key = [](const Entry& e) { return std::make_tuple(e.k, e.i, e.j); };
    const auto target = std::make_tuple(std::uint16_t(k), std::uint16_t(i), std::uint16_t(j));
    auto it = std::lower_bound(mEntries.begin(), mEntries.end(), target,
                               [&](const Entry& e, const auto& t) { return key(e) < t; });
    return (it != mEntries.end() && key(*it) == target) ? it->value : 0.0;
}

void TripleProduct::multiply(std::span<const double> a, std::span<const double> b, std::span<double> c) const {
    const std::size_t n = std::size_t(coefficientCount(mOrder));
    if (a.size() != n || b.size() != n || c.size() != n)
        NIMBUS_THROW(InvalidArgument("sh::TripleProduct::multiply: coefficients: expected " + std::to_string(n) +
                                     " values each, got " + std::to_string(a.size()) + ", " +
                                     std::to_string(b.size()) + ", " + std::to_string(c.size())));
    std::fill(c.begin(), c.end(), 0.0);
    for (const Entry& e : mEntries) c[e.k] += e.value * a[e.i] * b[e.j];
}

std::vector<double> TripleProduct::multiply(std::span<const double> a, std::span<const double> b) const {
    std::vector<double> c(std::size_t(coefficientCount(mOrder)));
    multiply(a, b, c);
    return c;
}

std::vector<double> TripleProduct::productMatrix(std::span<const double> a) const {
    const std::size_t n = std::size_t(coefficientCount(mOrder));
    if (a.size() != n)
        NIMBUS_THROW(InvalidArgument("sh::TripleProduct::productMatrix: a: expected " + std::to_string(n) +
                                     " values, got " + std::to_string(a.size())));
    std::vector<double> t(n * n, 0.0);
    for (const Entry& e : mEntries) t[std::size_t(e.k) * n + e.j] += e.value * a[e.i];
    return t;
}

} // namespace nimbus::sh
