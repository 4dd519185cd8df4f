// Real SH basis evaluation. See nimbus/sh/basis.h for the convention.
//
// Note [Recurrence]
// With z = cos θ and the azimuthal factors written as complex powers,
//     C_m + i S_m = (x + i y)^m = sin^m θ · (cos mφ + i sin mφ),
// every basis function is Y_l,0 = Q_l,0(z), Y_l,m = √2 Q_l,m(z) C_m, Y_l,−m = √2 Q_l,m(z) S_m
// (m > 0), where Q_l,m is the orthonormalised associated Legendre function with the
// sin^m θ factor removed and the Condon–Shortley phase kept. Q obeys
//     Q_0,0   = 1/√(4π)
//     Q_m,m   = −√((2m+1)/(2m)) · Q_m−1,m−1
//     Q_m+1,m = √(2m+3) · z · Q_m,m
//     Q_l,m   = a_l,m (z Q_l−1,m − b_l,m Q_l−2,m),
//               a_l,m = √((4l²−1)/(l²−m²)),  b_l,m = √(((l−1)²−m²)/(4(l−1)²−1)),
// the standard stable recurrence for fully normalised Legendre functions (e.g. Holmes &
// Featherstone 2002). Every factor is O(1): no factorials, so nothing overflows at l = 31,
// and without atan2 or sin θ the poles are as exact as the equator.
#include <nimbus/sh/basis.h>

#include <nimbus/core/error.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <numbers>
#include <string>

namespace nimbus::sh {

int bandOf(int i) {
    int l = int(std::sqrt(double(i)));
    while (l * l > i) --l;
    while ((l + 1) * (l + 1) <= i) ++l;
    return l;
}

void requireOrder(int order, int maxOrder, const char* who) {
    if (order < 1 || order > maxOrder)
        NIMBUS_THROW(InvalidArgument(std::string(who) + ": order: expected 1 to " +
                                     std::to_string(maxOrder) + ", got " + std::to_string(order)));
}

namespace {

glm::dvec3 normalisedOrThrow(const glm::dvec3& d, const char* who) {
    if (!std::isfinite(d.x) || !std::isfinite(d.y) || !std::isfinite(d.z))
        NIMBUS_THROW(InvalidArgument(std::string(who) + ": direction: expected finite components"));
    const double len = glm::length(d);
    if (!(len > 0.0))
        NIMBUS_THROW(InvalidArgument(std::string(who) + ": direction: expected a non-zero vector"));
    return d / len;
}

} // namespace

void evalBasis(int order, const glm::dvec3& dirIn, std::span<double> out) {
    requireOrder(order, kMaxShOrder, "sh::evalBasis");
    if (out.size() < std::size_t(coefficientCount(order)))
        NIMBUS_THROW(InvalidArgument("sh::evalBasis: out: expected " +
                                     std::to_string(coefficientCount(order)) + " values, got " +
                                     std::to_string(out.size())));
    const glm::dvec3 d = normalisedOrThrow(dirIn, "sh::evalBasis");
    const double x = d.x, y = d.y, z = d.z;
    const double sqrt2 = std::numbers::sqrt2;

    double qmm = 0.5 / std::sqrt(std::numbers::pi); // Q_0,0
    double cm = 1.0, sm = 0.0;                     // C_0 + i S_0 = 1
    for (int m = 0; m < order; ++m) {
        if (m > 0) {
            qmm *= -std::sqrt((2.0 * m + 1.0) / (2.0 * m));
            const double c = x * cm - y * sm;
            const double s = x * sm + y * cm;
            cm = c;
            sm = s;
        }
        // l = m
        double qPrev2 = 0.0, qPrev1 = qmm;
        auto store = [&](int l, double q) {
            if (m == 0) {
                out[std::size_t(index(l, 0))] = q;
            } else {
                out[std::size_t(index(l, m))] = sqrt2 * q * cm;
                out[std::size_t(index(l, -m))] = sqrt2 * q * sm;
            }
        };
        store(m, qmm);
        if (m + 1 < order) {
            const double q = std::sqrt(2.0 * m + 3.0) * z * qmm;
            store(m + 1, q);
            qPrev2 = qmm;
            qPrev1 = q;
        }
        for (int l = m + 2; l < order; ++l) {
            const double l2 = double(l) * l, m2 = double(m) * m, lm1 = double(l - 1);
            const double a = std::sqrt((4.0 * l2 - 1.0) / (l2 - m2));
            const double b = std::sqrt((lm1 * lm1 - m2) / (4.0 * lm1 * lm1 - 1.0));
            const double q = a * (z * qPrev1 - b * qPrev2);
            store(l, q);
            qPrev2 = qPrev1;
            qPrev1 = q;
        }
    }
}

std::vector<double> evalBasis(int order, const glm::dvec3& dir) {
    requireOrder(order, kMaxShOrder, "sh::evalBasis");
    std::vector<double> out(std::size_t(coefficientCount(order)));
    evalBasis(order, dir, out);
    return out;
}

double evalBasis(int l, int m, const glm::dvec3& dir) {
    if (l < 0 || m < -l || m > l)
        NIMBUS_THROW(InvalidArgument("sh::evalBasis: (l, m): expected l >= 0 and |m| <= l, got (" +
                                     std::to_string(l) + ", " + std::to_string(m) + ")"));
    return evalBasis(l + 1, dir)[std::size_t(index(l, m))];
}

double evalSum(int order, std::span<const double> coeffs, const glm::dvec3& dir) {
    if (coeffs.size() < std::size_t(coefficientCount(order)))
        NIMBUS_THROW(InvalidArgument("sh::evalSum: coeffs: expected " +
                                     std::to_string(coefficientCount(order)) + " values, got " +
                                     std::to_string(coeffs.size())));
    const std::vector<double> y = evalBasis(order, dir);
    double sum = 0.0;
    for (std::size_t i = 0; i < y.size(); ++i) sum += coeffs[i] * y[i];
    return sum;
}

void evalBasisFast(int order, const glm::vec3& d, std::span<float> out) {
    basisPolynomials(order, d.x, d.y, d.z, out.data());
}

void evalBasisBatch(int order, std::span<const glm::vec3> dirs, std::span<float> out) {
    requireOrder(order, kMaxShOrder, "sh::evalBasisBatch");
    const std::size_t n = std::size_t(coefficientCount(order));
    if (out.size() < dirs.size() * n)
        NIMBUS_THROW(InvalidArgument("sh::evalBasisBatch: out: expected " +
                                     std::to_string(dirs.size() * n) + " values, got " +
                                     std::to_string(out.size())));
    if (order <= kMaxFastOrder) {
        for (std::size_t k = 0; k < dirs.size(); ++k)
            evalBasisFast(order, dirs[k], out.subspan(k * n, n));
        return;
    }
    std::vector<double> tmp(n);
    for (std::size_t k = 0; k < dirs.size(); ++k) {
        evalBasis(order, glm::dvec3(dirs[k]), tmp);
        for (std::size_t i = 0; i < n; ++i) out[k * n + i] = float(tmp[i]);
    }
}

} // namespace nimbus::sh
