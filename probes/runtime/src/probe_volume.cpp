#include <nimbus/runtime/probe_volume.h>

#include <nimbus/core/error.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>

namespace nimbus::runtime {

ProbeVolume::ProbeVolume(lattice::ProbeField field) : mField(std::move(field)) {
    const int n = mField.coefficientCount();
    mFallback.assign(std::size_t(n), glm::vec3(0.0f));
    for (int i = 0; i < n; ++i) mIrradianceScale.push_back(float(sh::clampedCosineCoefficient(sh::bandOf(i))));
}

ProbeVolume ProbeVolume::load(const std::filesystem::path& file) { return ProbeVolume(lattice::readProbeFile(file)); }

void ProbeVolume::setFallback(std::vector<glm::vec3> sh) {
    if (sh.size() != std::size_t(mField.coefficientCount()))
        throw InvalidArgument("ProbeVolume::setFallback: expected " + std::to_string(mField.coefficientCount()) +
                              " coefficients, got " + std::to_string(sh.size()));
    mFallback = std::move(sh);
}

void ProbeVolume::radianceSH(const glm::vec3& pos, const glm::vec3& normal, const SampleOptions& o, std::span<glm::vec3> out) const {
    const lattice::ProbeField& f = mField;
    const int n = f.coefficientCount();
    const lattice::LatticeLayout& L = f.layout;
    for (int k = 0; k < n; ++k) out[std::size_t(k)] = glm::vec3(0.0f);
    glm::ivec3 base;
    glm::vec3 frac;
    float outsideDistance = 0.0f;
    for (int a = 0; a < 3; ++a) {
        const float raw = float((double(pos[a]) - L.origin[a]) / L.spacing);
        const float g = std::clamp(raw, 0.0f, float(L.dims[a] - 1));
        outsideDistance = std::max(outsideDistance, std::abs(raw - g) * float(L.spacing));
        base[a] = std::min(int(std::floor(g)), std::max(0, L.dims[a] - 2));
        frac[a] = L.dims[a] == 1 ? 0.0f : g - float(base[a]);
    }
    const bool useGradients = o.gradients && f.hasGradients;
    const bool leak = o.leakAware && f.hasDistances;
    const float nlen = glm::length(normal);
    const std::uint8_t usable = leak ? std::uint8_t(lattice::kProbeValid) : std::uint8_t(lattice::kProbeValid | lattice::kProbeFilled);
    float wsum = 0.0f;
    for (int round = 0; round < 2 && wsum <= 0.0f; ++round)
        for (int c = 0; c < 8; ++c) {
            const glm::ivec3 corner(c & 1, (c >> 1) & 1, (c >> 2) & 1);
            const glm::ivec3 p = base + corner;
            const std::int64_t idx = f.probeIndex(p);
            if (idx < 0) continue;
            const std::size_t i = std::size_t(idx);
            if (!(f.flags[i] & usable)) continue;
            float w = 1.0f;
            if (round == 0)
                for (int a = 0; a < 3; ++a) w *= corner[a] ? frac[a] : 1.0f - frac[a];
            if (w <= 0.0f) continue;
            const glm::vec3 probePos = glm::vec3(L.position(p)) + glm::vec3(f.offsets[3 * i], f.offsets[3 * i + 1], f.offsets[3 * i + 2]);
            const glm::vec3 dx = pos - probePos;
            if (leak) {
                const float dist = glm::length(dx);
                if (dist > 1e-6f) {
                    const glm::vec3 dir = dx / dist;
                    if (nlen > 0.0f) {
                        const float wrap = 0.5f * (glm::dot(-dir, normal / nlen) + 1.0f);
                        w *= wrap * wrap + 0.2f;
                    }
                    const int bin = lattice::distanceBin(glm::dvec3(dir));
                    const float mean = f.distances[i * lattice::kDistanceBins * 2 + std::size_t(bin) * 2];
                    const float mean2 = f.distances[i * lattice::kDistanceBins * 2 + std::size_t(bin) * 2 + 1];
                    if (dist > mean) {
                        const float var = std::max(mean2 - mean * mean, 1e-4f * float(L.spacing * L.spacing));
                        const float cheb = var / (var + (dist - mean) * (dist - mean));
                        w *= std::max(cheb * cheb * cheb, 1e-4f);
                    }
                }
                w = std::max(w, 1e-8f);
            }
            const float* s = f.shOf(i);
            const float* g = useGradients ? f.gradientOf(i) : nullptr;
            for (int k = 0; k < n; ++k) {
                glm::vec3 v(s[3 * k], s[3 * k + 1], s[3 * k + 2]);
                if (g)
                    for (int ch = 0; ch < 3; ++ch) v[ch] += g[9 * k + 3 * ch] * dx.x + g[9 * k + 3 * ch + 1] * dx.y + g[9 * k + 3 * ch + 2] * dx.z;
                out[std::size_t(k)] += w * v;
            }
            wsum += w;
        }
    if (wsum > 0.0f)
        for (int k = 0; k < n; ++k) out[std::size_t(k)] /= wsum;
    if (o.outside == Outside::Fade && outsideDistance > 0.0f) {
        const float t = o.fadeDistance > 0.0f ? std::min(1.0f, outsideDistance / o.fadeDistance) : 1.0f;
        for (int k = 0; k < n; ++k) out[std::size_t(k)] = (1.0f - t) * out[std::size_t(k)] + t * mFallback[std::size_t(k)];
    }
}

glm::vec3 ProbeVolume::irradiance(const glm::vec3& pos, const glm::vec3& normal, const SampleOptions& o) const {
    const int n = mField.coefficientCount();
    glm::vec3 sh[64];
    radianceSH(pos, normal, o, std::span<glm::vec3>(sh, std::size_t(n)));
    float y[64];
    const float len = glm::length(normal);
    const glm::vec3 dir = len > 0.0f ? normal / len : glm::vec3(0, 1, 0);
    if (mField.order <= sh::kMaxFastOrder) {
        sh::evalBasisFast(mField.order, dir, std::span<float>(y, std::size_t(n)));
    } else {
        double yd[64];
        sh::evalBasis(mField.order, glm::dvec3(dir), std::span<double>(yd, std::size_t(n)));
        for (int k = 0; k < n; ++k) y[k] = float(yd[k]);
    }
    glm::vec3 e(0.0f);
    for (int k = 0; k < n; ++k) e += mIrradianceScale[std::size_t(k)] * y[k] * sh[k];
    return e;
}

void ProbeVolume::irradianceBatch(std::span<const float> px, std::span<const float> py, std::span<const float> pz,
                                  std::span<const float> nx, std::span<const float> ny, std::span<const float> nz,
                                  std::span<float> r, std::span<float> g, std::span<float> b, const SampleOptions& o) const {
    const std::size_t count = px.size();
    if (py.size() != count || pz.size() != count || nx.size() != count || ny.size() != count || nz.size() != count ||
        r.size() < count || g.size() < count || b.size() < count)
        throw InvalidArgument("ProbeVolume::irradianceBatch: arrays: expected equal sizes (" + std::to_string(count) + ")");
    for (std::size_t i = 0; i < count; ++i) {
        const glm::vec3 e = irradiance({px[i], py[i], pz[i]}, {nx[i], ny[i], nz[i]}, o);
        r[i] = e.x;
        g[i] = e.y;
        b[i] = e.z;
    }
}

} // namespace nimbus::runtime
