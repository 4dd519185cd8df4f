// Neighbourhood transfer, evaluated (nimbus/prt/neighbourhood.h).
#include <nimbus/prt/neighbourhood.h>

#include <nimbus/core/error.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace nimbus::prt {

glm::vec3 neighbourhoodRadiance(const NeighbourhoodTransfer& t, const glm::vec3& p, std::span<const glm::vec3> lighting) {
    const int n = t.coefficientCount(), res = t.resolution;
    if (lighting.size() < std::size_t(n)) NIMBUS_THROW(InvalidArgument("neighbourhoodRadiance: lighting: expected at least " + std::to_string(n) + " coefficients"));
    // Grid coordinates of the point: cell centres at (i + 0.5) · size / res from the corner.
    const float gx = (p.x - (t.centreX - 0.5f * t.size)) / t.size * float(res) - 0.5f;
    const float gz = (p.z - (t.centreZ - 0.5f * t.size)) / t.size * float(res) - 0.5f;
    if (!(gx >= -0.5f && gz >= -0.5f && gx <= float(res) - 0.5f && gz <= float(res) - 0.5f)) return glm::vec3(0.0f);
    const float cx = std::clamp(gx, 0.0f, float(res - 1)), cz = std::clamp(gz, 0.0f, float(res - 1));
    const int last = std::max(res - 2, 0); // the lowest corner of the last cell
    const int i0 = std::min(int(cx), last), j0 = std::min(int(cz), last);
    const float fx = res > 1 ? cx - float(i0) : 0.0f, fz = res > 1 ? cz - float(j0) : 0.0f;
    glm::vec3 e(0.0f);
    for (int corner = 0; corner < 4; ++corner) {
        const int i = std::min(i0 + (corner & 1), res - 1), j = std::min(j0 + (corner >> 1), res - 1);
        const float w = (corner & 1 ? fx : 1.0f - fx) * (corner & 2 ? fz : 1.0f - fz);
        if (w == 0.0f) continue;
        const float* T = t.transfer.data() + (std::size_t(j) * std::size_t(res) + std::size_t(i)) * std::size_t(n) * 3;
        glm::vec3 d(0.0f);
        for (int k = 0; k < n; ++k) d += glm::vec3(T[3 * k], T[3 * k + 1], T[3 * k + 2]) * lighting[std::size_t(k)];
        e += w * d;
    }
    return e;
}

} // namespace nimbus::prt
