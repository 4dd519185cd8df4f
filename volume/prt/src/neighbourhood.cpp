// Neighbourhood transfer, evaluated (nimbus/prt/neighbourhood.h).
#include <nimbus/prt/neighbourhood.h>

#include <nimbus/core/error.h>

#include <glm/common.hpp>

#include <algorithm>
#include <cmath>
#include <string>

namespace nimbus::prt {

namespace {

// The grid points around a point and their bilinear weights (a weight of 0 for a corner the
// point does not use); false beyond the square.
struct Corners {
    std::size_t point[4];
    float weight[4];
};

bool cornersAt(const NeighbourhoodTransfer& t, const glm::vec3& p, Corners& c) {
    const int res = t.resolution;
    // Grid coordinates of the point: cell centres at (i + 0.5) · size / res from the corner.
    const float gx = (p.x - (t.centreX - 0.5f * t.size)) / t.size * float(res) - 0.5f;
    const float gz = (p.z - (t.centreZ - 0.5f * t.size)) / t.size * float(res) - 0.5f;
    if (!(gx >= -0.5f && gz >= -0.5f && gx <= float(res) - 0.5f && gz <= float(res) - 0.5f)) return false;
    const float cx = std::clamp(gx, 0.0f, float(res - 1)), cz = std::clamp(gz, 0.0f, float(res - 1));
    const int last = std::max(res - 2, 0); // the lowest corner of the last cell
    const int i0 = std::min(int(cx), last), j0 = std::min(int(cz), last);
    const float fx = res > 1 ? cx - float(i0) : 0.0f, fz = res > 1 ? cz - float(j0) : 0.0f;
    for (int corner = 0; corner < 4; ++corner) {
        const int i = std::min(i0 + (corner & 1), res - 1), j = std::min(j0 + (corner >> 1), res - 1);
        c.point[corner] = std::size_t(j) * std::size_t(res) + std::size_t(i);
        c.weight[corner] = (corner & 1 ? fx : 1.0f - fx) * (corner & 2 ? fz : 1.0f - fz);
    }
    return true;
}

} // namespace

glm::vec3 neighbourhoodRadiance(const NeighbourhoodTransfer& t, const glm::vec3& p, std::span<const glm::vec3> lighting) {
    const int n = t.coefficientCount();
    if (lighting.size() < std::size_t(n)) NIMBUS_THROW(InvalidArgument("neighbourhoodRadiance: lighting: expected at least " + std::to_string(n) + " coefficients"));
    Corners c;
    if (!cornersAt(t, p, c)) return glm::vec3(0.0f);
    glm::vec3 e(0.0f);
    for (int corner = 0; corner < 4; ++corner) {
        if (c.weight[corner] == 0.0f) continue;
        const float* T = t.transfer.data() + c.point[corner] * std::size_t(n) * 3;
        glm::vec3 d(0.0f);
        for (int k = 0; k < n; ++k) d += glm::vec3(T[3 * k], T[3 * k + 1], T[3 * k + 2]) * lighting[std::size_t(k)];
        e += c.weight[corner] * d;
    }
    return e;
}

bool neighbourhoodTransferAt(const NeighbourhoodTransfer& t, const glm::vec3& p, std::span<glm::vec3> out) {
    const std::size_t n = std::size_t(t.coefficientCount());
    if (out.size() < n) NIMBUS_THROW(InvalidArgument("neighbourhoodTransferAt: out: expected at least " + std::to_string(n) + " coefficients"));
    std::fill(out.begin(), out.begin() + std::ptrdiff_t(n), glm::vec3(0.0f));
    Corners c;
    if (!cornersAt(t, p, c)) return false;
    for (int corner = 0; corner < 4; ++corner) {
        if (c.weight[corner] == 0.0f) continue;
        const float* T = t.transfer.data() + c.point[corner] * n * 3;
        for (std::size_t k = 0; k < n; ++k) out[k] += c.weight[corner] * glm::vec3(T[3 * k], T[3 * k + 1], T[3 * k + 2]);
    }
    return true;
}

void shadeGround(const NeighbourhoodTransfer& t, std::span<const glm::vec3> lighting, const glm::vec3& groundAlbedo, std::span<glm::vec3> out) {
    const std::size_t n = std::size_t(t.coefficientCount());
    if (lighting.size() < n) NIMBUS_THROW(InvalidArgument("shadeGround: lighting: expected at least " + std::to_string(n) + " coefficients"));
    if (t.ground.empty()) NIMBUS_THROW(InvalidArgument("shadeGround: the neighbourhood transfer has no ground coupling"));
    if (t.ground.size() != out.size() * n * 3)
        NIMBUS_THROW(InvalidArgument("shadeGround: out: expected one value for each of the " + std::to_string(t.ground.size() / (n * 3)) + " vertices"));
    for (std::size_t v = 0; v < out.size(); ++v) {
        const float* G = t.ground.data() + v * n * 3;
        glm::vec3 d(0.0f);
        for (std::size_t k = 0; k < n; ++k) d += glm::vec3(G[3 * k], G[3 * k + 1], G[3 * k + 2]) * lighting[k];
        out[v] = glm::max(out[v] + groundAlbedo * d, glm::vec3(0.0f));
    }
}

} // namespace nimbus::prt
