// Local, deformable PRT: a vertex's zonal lobes as SH, and shading them (nimbus/prt/lobes.h).
#include <nimbus/prt/lobes.h>

#include <nimbus/core/cpu_dispatch.h>
#include <nimbus/core/error.h>
#include <nimbus/core/frame.h>
#include <nimbus/sh/basis.h>

#include <glm/geometric.hpp>

#include "packed_blocks.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace nimbus::prt {

void lobeTransferSH(const LobeTransfer& t, std::size_t v, const glm::mat3* frame, std::span<float> out) {
    const int order = t.order, n = order * order, K = t.lobes;
    if (out.size() < std::size_t(n) * 3) NIMBUS_THROW(InvalidArgument("lobeTransferSH: out: expected room for order² RGB values"));
    std::fill(out.begin(), out.begin() + std::ptrdiff_t(n * 3), 0.0f);
    const glm::dvec3 normal(t.normals[v]);
    if (glm::length(normal) == 0.0) return;
    const glm::dmat3 F = frame ? glm::dmat3(*frame) : Frame::fromZ(glm::normalize(normal)).matrix();
    std::vector<double> y(std::size_t(n), 0.0);
    for (int j = 0; j < K; ++j) {
        sh::evalBasis(order, glm::normalize(F * glm::dvec3(t.axes[v * std::size_t(K) + std::size_t(j)])), y);
        for (int l = 0; l < order; ++l)
            for (int c = 0; c < 3; ++c) {
                const double g = double(t.coefficients[((v * std::size_t(K) + std::size_t(j)) * std::size_t(order) + std::size_t(l)) * 3 + std::size_t(c)]);
                for (int m = -l; m <= l; ++m) out[std::size_t((l * (l + 1) + m) * 3 + c)] += float(g * zonalScale(l) * y[std::size_t(l * (l + 1) + m)]);
            }
    }
}

void shadeLobes(const LobeTransfer& t, std::span<const glm::mat3> frames, std::span<const glm::vec3> lighting, std::span<glm::vec3> out) {
    const int order = t.order, n = order * order, K = t.lobes;
    const std::size_t V = t.vertexCount();
    if (lighting.size() < std::size_t(n)) NIMBUS_THROW(InvalidArgument("prt::shadeLobes: lighting: expected at least " + std::to_string(n) + " coefficients"));
    if (!frames.empty() && frames.size() != V) NIMBUS_THROW(InvalidArgument("prt::shadeLobes: frames: expected one a vertex or none"));
    if (out.size() < V) NIMBUS_THROW(InvalidArgument("prt::shadeLobes: out: expected room for " + std::to_string(V) + " vertices"));
    float scale[kMaxTransferOrder];
    for (int l = 0; l < order; ++l) scale[l] = float(zonalScale(l));
    // The basis at each lobe's turned axis: hard-coded float polynomials to order 5 (within
    // 2e-6 of the double recurrence, sh/basis.h), the recurrence above.
    const bool fast = order <= sh::kMaxFastOrder;
    std::vector<double> yd(std::size_t(n), 0.0);
    std::vector<float> y(std::size_t(n), 0.0f);
    for (std::size_t v = 0; v < V; ++v) {
        out[v] = glm::vec3(0.0f);
        const glm::vec3 normal = t.normals[v];
        if (normal == glm::vec3(0.0f)) continue;
        const glm::mat3 F = frames.empty() ? glm::mat3(Frame::fromZ(glm::normalize(glm::dvec3(normal))).matrix()) : frames[v];
        glm::vec3 e(0.0f);
        for (int j = 0; j < K; ++j) {
            const glm::vec3 axis = glm::normalize(F * t.axes[v * std::size_t(K) + std::size_t(j)]);
            if (fast) {
                sh::evalBasisFast(order, axis, y);
            } else {
                sh::evalBasis(order, glm::dvec3(axis), yd);
                for (int k = 0; k < n; ++k) y[std::size_t(k)] = float(yd[std::size_t(k)]);
            }
            const float* g = t.coefficients.data() + (v * std::size_t(K) + std::size_t(j)) * std::size_t(order) * 3;
            for (int l = 0; l < order; ++l) {
                glm::vec3 d(0.0f);
                for (int m = -l; m <= l; ++m) d += y[std::size_t(l * (l + 1) + m)] * lighting[std::size_t(l * (l + 1) + m)];
                e += scale[l] * glm::vec3(g[3 * l], g[3 * l + 1], g[3 * l + 2]) * d;
            }
        }
        out[v] = e;
    }
}

PackedLobes packLobes(const LobeTransfer& t) {
    const std::size_t V = t.vertexCount(), K = std::size_t(std::max(t.lobes, 0)), order = std::size_t(t.order);
    if (t.lobes < 1 || t.lobes > kMaxLobes || t.order < 1 || t.order > kMaxTransferOrder || t.axes.size() != V * K || t.coefficients.size() != V * K * order * 3)
        NIMBUS_THROW(InvalidArgument("prt::packLobes: the lobes disagree with their " + std::to_string(V) + " vertices"));
    PackedLobes p;
    p.order = t.order;
    p.lobes = t.lobes;
    p.vertices = V;
    const std::size_t rows = 3 + 3 * order, blocks = (V + kShadeBlock - 1) / kShadeBlock;
    p.data.assign(blocks * K * rows * kShadeBlock, 0.0f);
    p.restFrames.assign(V, glm::mat3(1.0f));
    for (std::size_t v = 0; v < V; ++v) {
        const std::size_t b = v / kShadeBlock, lane = v % kShadeBlock;
        const bool has = t.normals[v] != glm::vec3(0.0f);
        if (has) p.restFrames[v] = glm::mat3(Frame::fromZ(glm::normalize(glm::dvec3(t.normals[v]))).matrix());
        for (std::size_t j = 0; j < K; ++j) {
            float* row = p.data.data() + (b * K + j) * rows * kShadeBlock + lane;
            const glm::vec3 axis = has ? t.axes[v * K + j] : glm::vec3(0.0f, 0.0f, 1.0f);
            for (int c = 0; c < 3; ++c) row[std::size_t(c) * kShadeBlock] = axis[c];
            for (std::size_t r = 0; r < 3 * order && has; ++r) row[(3 + r) * kShadeBlock] = t.coefficients[(v * K + j) * order * 3 + r];
        }
    }
    for (std::size_t v = V; v < blocks * kShadeBlock; ++v) // the last block's padding: +Z, nothing
        for (std::size_t j = 0; j < K; ++j) p.data[((v / kShadeBlock * K + j) * rows + 2) * kShadeBlock + v % kShadeBlock] = 1.0f;
    return p;
}

namespace {

// Note [Packed lobes]
// A block's lanes are vertices. Every step — the axis turned by the lane's frame and
// normalised, the basis polynomials at it, each band's dot product with the lighting, the sum
// over bands weighted by the zonal coefficients — is the same arithmetic on every lane, written
// as loops over the lanes (Lanes) that compilers vectorise. The lighting is scaled by
// √(4π/(2l+1)) once a call. Orders above sh::kMaxFastOrder evaluate the basis by its
// recurrences, on the lanes as well (laneBasis).
struct Lanes {
    float v[kShadeBlock];
};
[[gnu::always_inline]] inline Lanes operator+(const Lanes& a, const Lanes& b) { Lanes r; for (std::size_t i = 0; i < kShadeBlock; ++i) r.v[i] = a.v[i] + b.v[i]; return r; }
[[gnu::always_inline]] inline Lanes operator-(const Lanes& a, const Lanes& b) { Lanes r; for (std::size_t i = 0; i < kShadeBlock; ++i) r.v[i] = a.v[i] - b.v[i]; return r; }
[[gnu::always_inline]] inline Lanes operator*(const Lanes& a, const Lanes& b) { Lanes r; for (std::size_t i = 0; i < kShadeBlock; ++i) r.v[i] = a.v[i] * b.v[i]; return r; }
[[gnu::always_inline]] inline Lanes operator+(const Lanes& a, float b) { Lanes r; for (std::size_t i = 0; i < kShadeBlock; ++i) r.v[i] = a.v[i] + b; return r; }
[[gnu::always_inline]] inline Lanes operator-(const Lanes& a, float b) { Lanes r; for (std::size_t i = 0; i < kShadeBlock; ++i) r.v[i] = a.v[i] - b; return r; }
[[gnu::always_inline]] inline Lanes operator*(float a, const Lanes& b) { Lanes r; for (std::size_t i = 0; i < kShadeBlock; ++i) r.v[i] = a * b.v[i]; return r; }

// The real SH basis (Condon–Shortley phase, nimbus/sh/basis.h) on every lane, for orders the
// hard-coded polynomials do not reach: Y_lm = K_lm P̃_l^|m|(z) C_m or S_|m|, with C_m + i S_m =
// (x + i y)^m and P̃ the associated Legendre function over sin^|m| θ, both by their recurrences
// (polynomials in x, y, z: no trigonometry, no square root).
template <int Order>
[[gnu::always_inline]] inline void laneBasis(const Lanes& x, const Lanes& y, const Lanes& z, Lanes* out) {
    static const auto K = [] { // K_lm, m ≥ 0, with the √2 of m > 0
        std::array<float, Order * Order> k{};
        for (int l = 0; l < Order; ++l)
            for (int m = 0; m <= l; ++m) {
                double ratio = 1.0; // (l − m)! / (l + m)!
                for (int i = l - m + 1; i <= l + m; ++i) ratio /= double(i);
                k[std::size_t(l * (l + 1) + m)] = float(std::sqrt((2.0 * l + 1.0) / (4.0 * kPi) * ratio) * (m > 0 ? std::sqrt(2.0) : 1.0));
            }
        return k;
    }();
    Lanes C[Order], S[Order];
    for (std::size_t i = 0; i < kShadeBlock; ++i) {
        C[0].v[i] = 1.0f;
        S[0].v[i] = 0.0f;
    }
    for (int m = 1; m < Order; ++m) {
        C[m] = C[m - 1] * x - S[m - 1] * y;
        S[m] = S[m - 1] * x + C[m - 1] * y;
    }
    for (int m = 0; m < Order; ++m) {
        double pmm = 1.0; // P̃_m^m = (−1)^m (2m − 1)!!
        for (int i = 1; i <= m; ++i) pmm *= -(2.0 * i - 1.0);
        Lanes prev2, prev = Lanes{} + float(pmm);
        Lanes pl = prev;
        for (int l = m; l < Order; ++l) {
            if (l == m + 1) {
                pl = float(2 * m + 1) * z * prev;
            } else if (l > m + 1) {
                pl = (float(2 * l - 1) / float(l - m)) * z * prev - (float(l + m - 1) / float(l - m)) * prev2;
            }
            if (l > m) {
                prev2 = prev;
                prev = pl;
            }
            const float k = K[std::size_t(l * (l + 1) + m)];
            if (m == 0) {
                out[l * (l + 1)] = k * pl;
            } else {
                out[l * (l + 1) + m] = k * pl * C[m];
                out[l * (l + 1) - m] = k * pl * S[m];
            }
        }
    }
}

template <int Order>
[[gnu::always_inline]] inline void lobeBlocksOf(const PackedLobes& p, std::size_t first, std::size_t blocks, const glm::mat3* frames, const float* lighting,
                                                float* rgb) {
    constexpr int n = Order * Order;
    constexpr std::size_t L = kShadeBlock, rows = 3 + 3 * Order;
    const std::size_t K = std::size_t(p.lobes);
    for (std::size_t b = 0; b < blocks; ++b) {
        const std::size_t block = first + b;
        Lanes f[9]; // the lanes' frames, column-major (f[3·col + row])
        for (std::size_t i = 0; i < L; ++i) {
            const std::size_t v = block * L + i;
            const glm::mat3 F = v < p.vertices ? frames[v] : glm::mat3(1.0f);
            for (int e = 0; e < 9; ++e) f[e].v[i] = F[e / 3][e % 3];
        }
        Lanes acc[3] = {};
        for (std::size_t j = 0; j < K; ++j) {
            const float* d = p.data.data() + (block * K + j) * rows * L;
            Lanes s[3];
            for (int r = 0; r < 3; ++r)
                for (std::size_t i = 0; i < L; ++i) s[r].v[i] = f[r].v[i] * d[i] + f[3 + r].v[i] * d[L + i] + f[6 + r].v[i] * d[2 * L + i];
            for (std::size_t i = 0; i < L; ++i) {
                const float len2 = s[0].v[i] * s[0].v[i] + s[1].v[i] * s[1].v[i] + s[2].v[i] * s[2].v[i];
                const float inv = len2 > 0.0f ? 1.0f / std::sqrt(len2) : 0.0f;
                for (int r = 0; r < 3; ++r) s[r].v[i] *= inv;
            }
            Lanes y[n];
            if constexpr (Order <= sh::kMaxFastOrder) {
                sh::basisPolynomials(Order, s[0], s[1], s[2], y);
            } else {
                laneBasis<Order>(s[0], s[1], s[2], y);
            }
            for (int l = 0; l < Order; ++l)
                for (int c = 0; c < 3; ++c) {
                    Lanes dot = {};
                    for (int m = -l; m <= l; ++m) {
                        const int k = l * (l + 1) + m;
                        const float lk = lighting[3 * k + c];
                        for (std::size_t i = 0; i < L; ++i) dot.v[i] += y[k].v[i] * lk;
                    }
                    const float* g = d + (3 + 3 * std::size_t(l) + std::size_t(c)) * L;
                    for (std::size_t i = 0; i < L; ++i) acc[c].v[i] += g[i] * dot.v[i];
                }
        }
        float* o = rgb + b * 3 * L;
        for (std::size_t i = 0; i < L; ++i)
            for (int c = 0; c < 3; ++c) o[3 * i + std::size_t(c)] = acc[c].v[i];
    }
}

// One function for the CPU clones (compilers do not clone templates), every order inlined in it.
NIMBUS_CPU_CLONES
void lobeBlocks(const PackedLobes& p, std::size_t first, std::size_t blocks, const glm::mat3* frames, const float* lighting, float* rgb) {
    static_assert(kMaxTransferOrder == 8, "an instance a transfer order");
    switch (p.order) {
    case 1: lobeBlocksOf<1>(p, first, blocks, frames, lighting, rgb); break;
    case 2: lobeBlocksOf<2>(p, first, blocks, frames, lighting, rgb); break;
    case 3: lobeBlocksOf<3>(p, first, blocks, frames, lighting, rgb); break;
    case 4: lobeBlocksOf<4>(p, first, blocks, frames, lighting, rgb); break;
    case 5: lobeBlocksOf<5>(p, first, blocks, frames, lighting, rgb); break;
    case 6: lobeBlocksOf<6>(p, first, blocks, frames, lighting, rgb); break;
    case 7: lobeBlocksOf<7>(p, first, blocks, frames, lighting, rgb); break;
    default: lobeBlocksOf<8>(p, first, blocks, frames, lighting, rgb); break;
    }
}

} // namespace

void shadeLobes(const PackedLobes& p, std::span<const glm::mat3> frames, std::span<const glm::vec3> lighting, std::span<glm::vec3> out) {
    const std::size_t n = std::size_t(p.order) * std::size_t(p.order), V = p.vertices;
    if (p.order < 1 || p.order > kMaxTransferOrder) NIMBUS_THROW(InvalidArgument("prt::shadeLobes: the packed lobes have no order"));
    if (lighting.size() < n) NIMBUS_THROW(InvalidArgument("prt::shadeLobes: lighting: expected at least " + std::to_string(n) + " coefficients"));
    if (!frames.empty() && frames.size() != V) NIMBUS_THROW(InvalidArgument("prt::shadeLobes: frames: expected one a vertex or none"));
    if (out.size() < V) NIMBUS_THROW(InvalidArgument("prt::shadeLobes: out: expected room for " + std::to_string(V) + " vertices"));
    float scaled[3 * kMaxTransferOrder * kMaxTransferOrder];
    for (int l = 0; l < p.order; ++l)
        for (int m = -l; m <= l; ++m)
            for (int c = 0; c < 3; ++c) scaled[3 * (l * (l + 1) + m) + c] = float(zonalScale(l)) * lighting[std::size_t(l * (l + 1) + m)][c];
    const glm::mat3* F = frames.empty() ? p.restFrames.data() : frames.data();
    detail::forEachBlockRun(V, out, [&](std::size_t first, std::size_t blocks, float* rgb) { lobeBlocks(p, first, blocks, F, scaled, rgb); });
}

} // namespace nimbus::prt
