// Local, deformable PRT: a vertex's zonal lobes as SH, and shading them (nimbus/prt/lobes.h).
#include <nimbus/prt/lobes.h>

#include <nimbus/core/error.h>
#include <nimbus/core/frame.h>
#include <nimbus/sh/basis.h>

#include <glm/geometric.hpp>

#include <algorithm>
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

} // namespace nimbus::prt
