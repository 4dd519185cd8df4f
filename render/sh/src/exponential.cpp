// exp* and log* in the SH product algebra (nimbus/sh/exponential.h).
#include <nimbus/sh/exponential.h>

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace nimbus::sh {

namespace {
const double kUnitDC = 2.0 * std::sqrt(kPi); // SH coefficient of the constant 1 (Y₀₀ = 1/(2√π))

void requireSizes(const TripleProduct& product, std::size_t in, std::size_t out, const char* who) {
    const std::size_t nn = std::size_t(product.order()) * std::size_t(product.order());
    if (in < nn || out < nn)
        NIMBUS_THROW(InvalidArgument(std::string(who) + ": expected spans of at least " + std::to_string(nn) + " coefficients, got " +
                                     std::to_string(in) + " and " + std::to_string(out)));
}
} // namespace

// Note [exp*]. In the algebra of order-n SH vectors with the truncated product a * b
// (sh::TripleProduct), exp*(f) = Σ f^k / k!. Ren et al. isolate the DC term, which commutes
// with everything and exponentiates as a scalar: exp*(f) = e^{f₀/(2√π)} exp*(f̂), f̂ = f − f₀.
// The rest is evaluated by scaling and squaring: with s = ‖f̂‖ n / (2√π) — a bound on
// max |f̂(ω)| (Cauchy–Schwarz and Σ Y_i² = n²/4π) — and h = f̂ / 2^k for the least k with
// s / 2^k ≤ 1/2, exp*(h) ≈ 1 + h(1 + h/2(1 + h/3(1 + h/4))) (truncation ≤ 0.5⁵/5! = 2.6e-4
// relative) by 3 products, then squared k times. 3 + k products in all, whatever the number
// of blockers summed into f; Ren et al.'s optimal-linear table would be cheaper still (one
// scaled sum) at some accuracy.
void expStar(const TripleProduct& product, std::span<const double> f, std::span<double> out) {
    requireSizes(product, f.size(), out.size(), "sh::expStar");
    const int n = product.order();
    const std::size_t nn = std::size_t(n) * std::size_t(n);
    thread_local std::vector<double> h, e, t; // no allocation per call once a thread has run one
    h.assign(f.begin(), f.begin() + std::ptrdiff_t(nn));
    e.assign(nn, 0.0);
    t.resize(nn);
    const double dc = h[0] / kUnitDC;
    h[0] = 0.0;
    double norm = 0.0;
    for (double v : h) norm += v * v;
    const double bound = std::sqrt(norm) * n / kUnitDC;
    int k = 0;
    while (bound / std::ldexp(1.0, k) > 0.5 && k < 60) ++k;
    for (double& v : h) v = std::ldexp(v, -k);
    e[0] = kUnitDC; // 1
    for (int term = 4; term >= 1; --term) {
        // e ← 1 + (h / term) * e
        product.multiply(h, e, t);
        for (std::size_t i = 0; i < nn; ++i) e[i] = t[i] / term;
        e[0] += kUnitDC;
    }
    for (int s = 0; s < k; ++s) {
        product.multiply(e, e, t);
        e.swap(t);
    }
    const double scale = std::exp(dc);
    for (std::size_t i = 0; i < nn; ++i) out[i] = scale * e[i];
}

namespace {

// Solves A x = b (A n×n row-major, overwritten) by Gaussian elimination with partial
// pivoting; false when singular.
bool solveDense(std::vector<double>& A, std::vector<double>& b, std::size_t n) {
    for (std::size_t c = 0; c < n; ++c) {
        std::size_t p = c;
        for (std::size_t r = c + 1; r < n; ++r)
            if (std::abs(A[r * n + c]) > std::abs(A[p * n + c])) p = r;
        if (!(std::abs(A[p * n + c]) > 1e-300)) return false;
        if (p != c) {
            for (std::size_t k = 0; k < n; ++k) std::swap(A[c * n + k], A[p * n + k]);
            std::swap(b[c], b[p]);
        }
        for (std::size_t r = c + 1; r < n; ++r) {
            const double f = A[r * n + c] / A[c * n + c];
            if (f == 0.0) continue;
            for (std::size_t k = c; k < n; ++k) A[r * n + k] -= f * A[c * n + k];
            b[r] -= f * b[c];
        }
    }
    for (std::size_t c = n; c-- > 0;) {
        double v = b[c];
        for (std::size_t k = c + 1; k < n; ++k) v -= A[c * n + k] * b[k];
        b[c] = v / A[c * n + c];
    }
    for (std::size_t c = 0; c < n; ++c)
        if (!std::isfinite(b[c])) return false;
    return true;
}

double norm2(std::span<const double> v) {
    double s = 0.0;
    for (double x : v) s += x * x;
    return std::sqrt(s);
}

} // namespace

// Newton on F(f) = exp*(f) − g with the Jacobian approximated by multiplication by exp*(f)
// (exact in a commutative, associative algebra; the truncated product is commutative but
// only nearly associative), each step halved until the residual falls. Stops at a residual
// of 1e-9 ‖g‖, after 12 steps, or when no step helps; returns the best iterate.
void logStar(const TripleProduct& product, std::span<const double> g, std::span<const double> initial, std::span<double> out) {
    requireSizes(product, std::min(g.size(), initial.size()), out.size(), "sh::logStar");
    const std::size_t nn = std::size_t(product.order()) * std::size_t(product.order());
    std::vector<double> f(initial.begin(), initial.begin() + std::ptrdiff_t(nn)), e(nn), r(nn), trial(nn), A;
    auto residual = [&](const std::vector<double>& x, std::vector<double>& ex, std::vector<double>& res) {
        expStar(product, x, ex);
        for (std::size_t i = 0; i < nn; ++i) res[i] = g[i] - ex[i];
        return norm2(res);
    };
    double err = residual(f, e, r);
    const double goal = 1e-9 * norm2(g);
    std::vector<double> eTrial(nn), rTrial(nn);
    for (int it = 0; it < 12 && err > goal; ++it) {
        A = product.productMatrix(e);
        std::vector<double> step = r;
        if (!solveDense(A, step, nn)) break;
        bool improved = false;
        for (double scale = 1.0; scale > 1.0 / 64; scale *= 0.5) {
            for (std::size_t i = 0; i < nn; ++i) trial[i] = f[i] + scale * step[i];
            const double t = residual(trial, eTrial, rTrial);
            if (t < err) {
                f.swap(trial);
                e.swap(eTrial);
                r.swap(rTrial);
                err = t;
                improved = true;
                break;
            }
        }
        if (!improved) break;
    }
    std::copy(f.begin(), f.end(), out.begin());
}

} // namespace nimbus::sh
