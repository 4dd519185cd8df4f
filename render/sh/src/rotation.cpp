#include <nimbus/sh/rotation.h>

#include <nimbus/sh/basis.h>

#include <nimbus/core/error.h>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include <cmath>
#include <numbers>
#include <string>

namespace nimbus::sh {

namespace {

// Band matrix accessor with signed indices.
struct Band {
    int l;
    std::vector<double>* data;
    double& operator()(int m, int n) const {
        return (*data)[std::size_t((m + l) * (2 * l + 1) + (n + l))];
    }
};

double delta(int a, int b) { return a == b ? 1.0 : 0.0; }

// Ivanic–Ruedenberg's P function (Table 2 of the 1996 paper, as corrected in 1998).
double P(int i, int a, int b, int l, const Band& r1, const Band& prev) {
    if (b == l) return r1(i, 1) * prev(a, l - 1) - r1(i, -1) * prev(a, -l + 1);
    if (b == -l) return r1(i, 1) * prev(a, -l + 1) + r1(i, -1) * prev(a, l - 1);
    return r1(i, 0) * prev(a, b);
}

} // namespace

ShRotation::ShRotation(const glm::dmat3& rotation, int order) : mOrder(order), mRotation(rotation) {
    requireOrder(order, kMaxRotationOrder, "sh::ShRotation");
    for (int c = 0; c < 3; ++c) {
        const glm::dvec3 col = rotation[c];
        if (!std::isfinite(col.x) || !std::isfinite(col.y) || !std::isfinite(col.z))
            NIMBUS_THROW(InvalidArgument("sh::ShRotation: rotation: expected finite entries"));
    }
    const glm::dmat3 shouldBeIdentity = glm::transpose(rotation) * rotation;
    double err = 0.0;
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) err = std::max(err, std::abs(shouldBeIdentity[a][b] - delta(a, b)));
    const double det = glm::determinant(rotation);
    if (err > 1e-6 || std::abs(det - 1.0) > 1e-6)
        NIMBUS_THROW(InvalidArgument("sh::ShRotation: rotation: expected an orthonormal matrix with "
                                     "determinant +1, got |RᵀR − I| = " + std::to_string(err) +
                                     ", det = " + std::to_string(det)));

    mBands.resize(std::size_t(order));
    mBands[0] = {1.0};
    if (order == 1) return;

    // Band 1 without the Condon–Shortley phase: basis (y, z, x) for m = −1, 0, 1, so the
    // band matrix is R with rows and columns permuted. glm is column-major: R[col][row].
    std::vector<std::vector<double>> noPhase(static_cast<std::size_t>(order));
    noPhase[0] = {1.0};
    noPhase[1].assign(9, 0.0);
    const int perm[3] = {1, 2, 0}; // m = −1 → y, 0 → z, 1 → x
    Band r1{1, &noPhase[1]};
    for (int m = -1; m <= 1; ++m)
        for (int n = -1; n <= 1; ++n) r1(m, n) = rotation[perm[n + 1]][perm[m + 1]];

    for (int l = 2; l < order; ++l) {
        noPhase[std::size_t(l)].assign(std::size_t((2 * l + 1) * (2 * l + 1)), 0.0);
        Band cur{l, &noPhase[std::size_t(l)]};
        Band prev{l - 1, &noPhase[std::size_t(l - 1)]};
        for (int m = -l; m <= l; ++m)
            for (int n = -l; n <= l; ++n) {
                const double d = (std::abs(n) < l) ? double((l + n) * (l - n)) : double((2 * l) * (2 * l - 1));
                const int am = std::abs(m);
                const double u = std::sqrt(double((l + m) * (l - m)) / d);
                const double v = 0.5 * std::sqrt((1.0 + delta(m, 0)) * double((l + am - 1) * (l + am)) / d) *
                                 (1.0 - 2.0 * delta(m, 0));
                const double w = -0.5 * std::sqrt(double(std::max(0, (l - am - 1) * (l - am))) / d) *
                                 (1.0 - delta(m, 0));
                double value = 0.0;
                if (u != 0.0) value += u * P(0, m, n, l, r1, prev);
                if (v != 0.0) {
                    double V;
                    if (m == 0)
                        V = P(1, 1, n, l, r1, prev) + P(-1, -1, n, l, r1, prev);
                    else if (m > 0)
                        V = P(1, m - 1, n, l, r1, prev) * std::sqrt(1.0 + delta(m, 1)) -
                            P(-1, -m + 1, n, l, r1, prev) * (1.0 - delta(m, 1));
                    else
                        V = P(1, m + 1, n, l, r1, prev) * (1.0 - delta(m, -1)) +
                            P(-1, -m - 1, n, l, r1, prev) * std::sqrt(1.0 + delta(m, -1));
                    value += v * V;
                }
                if (w != 0.0) {
                    const double W = m > 0 ? P(1, m + 1, n, l, r1, prev) + P(-1, -m - 1, n, l, r1, prev)
                                           : P(1, m - 1, n, l, r1, prev) - P(-1, -m + 1, n, l, r1, prev);
                    value += w * W;
                }
                cur(m, n) = value;
            }
    }

    // Note [Phase]
    // With the Condon–Shortley phase, Y_l,m = (−1)^m Y'_l,m (Y' without it), so the band
    // matrix in nimbus's basis is D M' D with D = diag((−1)^m).
    for (int l = 1; l < order; ++l) {
        mBands[std::size_t(l)] = noPhase[std::size_t(l)];
        Band b{l, &mBands[std::size_t(l)]};
        for (int m = -l; m <= l; ++m)
            for (int n = -l; n <= l; ++n)
                if ((m + n) % 2 != 0) b(m, n) = -b(m, n);
    }
}

void ShRotation::apply(std::span<const double> in, std::span<double> out) const {
    if (out.size() < in.size())
        NIMBUS_THROW(InvalidArgument("sh::ShRotation::apply: out: expected at least " +
                                     std::to_string(in.size()) + " values, got " + std::to_string(out.size())));
    const int bands = std::min(mOrder, int(std::sqrt(double(in.size()))));
    if (bands * bands != int(in.size()))
        NIMBUS_THROW(InvalidArgument("sh::ShRotation::apply: in: expected a square number of coefficients, got " +
                                     std::to_string(in.size())));
    if (bands < int(std::sqrt(double(in.size()))))
        NIMBUS_THROW(InvalidArgument("sh::ShRotation::apply: in: order " +
                                     std::to_string(int(std::sqrt(double(in.size())))) +
                                     " exceeds the rotation's order " + std::to_string(mOrder)));
    for (int l = 0; l < bands; ++l) {
        const int size = 2 * l + 1;
        const std::size_t base = std::size_t(l * l);
        const std::vector<double>& m = mBands[std::size_t(l)];
        for (int r = 0; r < size; ++r) {
            double sum = 0.0;
            for (int c = 0; c < size; ++c) sum += m[std::size_t(r * size + c)] * in[base + std::size_t(c)];
            out[base + std::size_t(r)] = sum;
        }
    }
}

std::vector<double> ShRotation::apply(std::span<const double> in) const {
    std::vector<double> out(in.size());
    apply(in, out);
    return out;
}

void ShRotation::applyRgb(const std::vector<glm::dvec3>& in, std::vector<glm::dvec3>& out) const {
    const int n = int(std::sqrt(double(in.size())));
    if (n > mOrder)
        NIMBUS_THROW(InvalidArgument("sh::ShRotation::apply: order " + std::to_string(n) +
                                     " exceeds the rotation's order " + std::to_string(mOrder)));
    out.resize(in.size());
    for (int l = 0; l < n; ++l) {
        const int size = 2 * l + 1;
        const std::size_t base = std::size_t(l * l);
        const std::vector<double>& m = mBands[std::size_t(l)];
        for (int r = 0; r < size; ++r) {
            glm::dvec3 sum(0.0);
            for (int c = 0; c < size; ++c) sum += m[std::size_t(r * size + c)] * in[base + std::size_t(c)];
            out[base + std::size_t(r)] = sum;
        }
    }
}

namespace {

// c ← S(Rz(φ)) c in place: band l's pair (m, −m), m > 0, turns by mφ. With nimbus's real
// basis (Y_l,m ∝ cos mϕ, Y_l,−m ∝ sin mϕ), g(ω) = f(Rz(φ)ᵀ ω) gives
// c'_m = cos(mφ) c_m − sin(mφ) c_−m and c'_−m = sin(mφ) c_m + cos(mφ) c_−m.
void rotateAboutZ(int order, double phi, std::span<double> c) {
    const double c1 = std::cos(phi), s1 = std::sin(phi);
    double cm = 1.0, sm = 0.0; // cos(mφ), sin(mφ) by the angle-addition recurrence
    for (int m = 1; m < order; ++m) {
        const double cn = cm * c1 - sm * s1;
        sm = sm * c1 + cm * s1;
        cm = cn;
        for (int l = m; l < order; ++l) {
            double& a = c[std::size_t(index(l, m))];
            double& b = c[std::size_t(index(l, -m))];
            const double x = a, y = b;
            a = cm * x - sm * y;
            b = sm * x + cm * y;
        }
    }
}

glm::dmat3 rotationX(double angle) {
    const double c = std::cos(angle), s = std::sin(angle);
    return glm::dmat3(glm::dvec3(1, 0, 0), glm::dvec3(0, c, s), glm::dvec3(0, -s, c)); // columns
}

} // namespace

ZyzRotator::ZyzRotator(int order)
    : mOrder(order), mA(rotationX(-0.5 * std::numbers::pi), order), mAt(rotationX(0.5 * std::numbers::pi), order) {
    requireOrder(order, kMaxZyzOrder, "sh::ZyzRotator");
}

void ZyzRotator::apply(const glm::dmat3& R, std::span<const double> in, std::span<double> out) const {
    // R = Rz(α) Ry(β) Rz(γ); r(i, j) = row i, column j = R[j][i] (glm is column-major).
    auto r = [&](int i, int j) { return R[j][i]; };
    const double sb = std::hypot(r(0, 2), r(1, 2));
    double alpha, beta, gamma;
    if (sb > 1e-12) {
        alpha = std::atan2(r(1, 2), r(0, 2));
        beta = std::atan2(sb, r(2, 2));
        gamma = std::atan2(r(2, 1), -r(2, 0));
    } else if (r(2, 2) > 0.0) { // β = 0: R = Rz(α)
        alpha = std::atan2(r(1, 0), r(0, 0));
        beta = gamma = 0.0;
    } else { // β = π: R = Rz(α) Ry(π)
        alpha = std::atan2(-r(1, 0), -r(0, 0));
        beta = std::numbers::pi;
        gamma = 0.0;
    }
    const std::size_t nn = std::size_t(mOrder) * std::size_t(mOrder);
    double tmp[kMaxZyzCoefficients];
    std::span<double> t(tmp, nn);
    // S(R) = S(Rz(α)) S(A) S(Rz(β)) S(Aᵀ) S(Rz(γ)), applied right to left.
    std::copy(in.begin(), in.begin() + std::ptrdiff_t(nn), t.begin());
    rotateAboutZ(mOrder, gamma, t);
    const std::span<double> o = out.first(nn);
    mAt.apply(t, o);
    rotateAboutZ(mOrder, beta, o);
    mA.apply(o, t);
    rotateAboutZ(mOrder, alpha, t);
    std::copy(t.begin(), t.end(), out.begin());
}

void rotateZonal(std::span<const double> zonal, const glm::dvec3& axis, std::span<double> out) {
    const int order = int(zonal.size());
    requireOrder(order, kMaxShOrder, "sh::rotateZonal");
    if (out.size() < std::size_t(coefficientCount(order)))
        NIMBUS_THROW(InvalidArgument("sh::rotateZonal: out: expected " + std::to_string(coefficientCount(order)) +
                                     " values, got " + std::to_string(out.size())));
    evalBasis(order, axis, out);
    for (int l = 0; l < order; ++l) {
        const double s = std::sqrt(4.0 * std::numbers::pi / (2.0 * l + 1.0)) * zonal[std::size_t(l)];
        for (int m = -l; m <= l; ++m) out[std::size_t(index(l, m))] *= s;
    }
}

std::vector<double> rotateZonal(std::span<const double> zonal, const glm::dvec3& axis) {
    std::vector<double> out(zonal.size() * zonal.size());
    rotateZonal(zonal, axis, out);
    return out;
}

glm::dmat3 rotationAboutAxis(const glm::dvec3& axisIn, double angle) {
    const glm::dvec3 a = glm::normalize(axisIn);
    const double c = std::cos(angle), s = std::sin(angle), t = 1.0 - c;
    // Rodrigues' formula, written column by column (glm is column-major).
    return glm::dmat3(glm::dvec3(t * a.x * a.x + c, t * a.x * a.y + s * a.z, t * a.x * a.z - s * a.y),
                      glm::dvec3(t * a.x * a.y - s * a.z, t * a.y * a.y + c, t * a.y * a.z + s * a.x),
                      glm::dvec3(t * a.x * a.z + s * a.y, t * a.y * a.z - s * a.x, t * a.z * a.z + c));
}

std::vector<double> discSH(int order, const glm::dvec3& axis, double alpha) {
    std::vector<double> out(std::size_t(coefficientCount(order)));
    if (alpha <= 0.0) {
        evalBasis(order, axis, out);
        return out;
    }
    // Uniform radiance L over a cap of half-angle α about the axis: c_l,0 = L √((2l+1)/4π) ·
    // 2π ∫_cosα^1 P_l, with ∫_x^1 P_l = (P_l−1(x) − P_l+1(x))/(2l+1); E = L π sin²α.
    const double x = std::cos(alpha);
    const double L = 1.0 / (std::numbers::pi * std::sin(alpha) * std::sin(alpha));
    std::vector<double> zonal(static_cast<std::size_t>(order));
    double pPrev = 1.0, pCur = x; // P_{l-1}, P_l for l = 1
    for (int l = 0; l < order; ++l) {
        double integral;
        if (l == 0) {
            integral = 1.0 - x;
        } else {
            const double pNext = ((2.0 * l + 1.0) * x * pCur - l * pPrev) / (l + 1.0);
            integral = (pPrev - pNext) / (2.0 * l + 1.0);
            pPrev = pCur;
            pCur = pNext;
        }
        zonal[std::size_t(l)] = L * std::sqrt((2.0 * l + 1.0) / (4.0 * std::numbers::pi)) * 2.0 * std::numbers::pi * integral;
    }
    return rotateZonal(zonal, axis);
}


} // namespace nimbus::sh
