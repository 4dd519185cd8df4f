// A PRT object lit by a bake (nimbus/prt/probe_lighting.h).
#include <nimbus/prt/probe_lighting.h>

#include "packed_blocks.h"

#include <nimbus/core/cpu_dispatch.h>
#include <nimbus/core/error.h>
#include <nimbus/lattice/runtime_light.h>
#include <nimbus/sh/basis.h>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include <algorithm>
#include <cmath>
#include <string>

namespace nimbus::prt {

void probeRadianceSH(const runtime::ProbeVolume& probes, const glm::vec3& p, int order, const runtime::SampleOptions& options,
                     std::span<glm::vec3> out) {
    if (order < 1 || order > kMaxTransferOrder)
        NIMBUS_THROW(InvalidArgument("probeRadianceSH: order: expected 1 to " + std::to_string(kMaxTransferOrder) + ", got " + std::to_string(order)));
    const std::size_t n = std::size_t(order * order);
    if (out.size() < n) NIMBUS_THROW(InvalidArgument("probeRadianceSH: out: expected room for " + std::to_string(n) + " coefficients"));
    std::fill(out.begin(), out.begin() + std::ptrdiff_t(n), glm::vec3(0.0f));
    runtime::SampleOptions baked = options;
    baked.layer = runtime::Layer::Baked;
    const int probeOrder = probes.order();
    std::vector<glm::vec3> sh(std::size_t(probeOrder * probeOrder));
    probes.radianceSH(p, glm::vec3(0.0f), baked, sh);
    // The lower orders of a real SH basis are the same functions at any order: copy them.
    for (int l = 0; l < std::min(order, probeOrder); ++l)
        for (int m = -l; m <= l; ++m) out[std::size_t(l * (l + 1) + m)] = sh[std::size_t(l * (l + 1) + m)];
    const std::vector<lattice::RuntimeLight>& lights = probes.runtimeLights();
    if (options.layer == runtime::Layer::Baked || lights.empty()) return;
    std::vector<float> visible(lights.size());
    probes.lightVisibility(p, glm::vec3(0.0f), options, visible);
    std::vector<double> y(n);
    for (std::size_t l = 0; l < lights.size(); ++l) {
        const lattice::Incident in = lattice::incidentLight(lights[l], p);
        sh::evalBasis(order, glm::dvec3(in.towards), y);
        const glm::vec3 e = visible[l] * in.irradiance;
        for (std::size_t k = 0; k < n; ++k) out[k] += float(y[k]) * e;
    }
}

namespace {

void checkPose(const ObjectPose& pose) {
    if (!(pose.scale > 0.0) || !std::isfinite(pose.scale)) NIMBUS_THROW(InvalidArgument("lightObject: pose: scale: expected a finite number > 0"));
    const glm::dmat3& r = pose.rotation;
    const glm::dmat3 e = glm::transpose(r) * r;
    double off = 0.0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) off = std::max(off, std::abs(e[i][j] - (i == j ? 1.0 : 0.0)));
    if (!(off < 1e-4) || !(glm::determinant(r) > 0.0)) NIMBUS_THROW(InvalidArgument("lightObject: pose: rotation: expected a proper rotation (orthonormal, determinant +1)"));
    for (int k = 0; k < 3; ++k)
        if (!std::isfinite(pose.translation[k])) NIMBUS_THROW(InvalidArgument("lightObject: pose: translation: expected finite numbers"));
}

ObjectLighting lightBox(const runtime::ProbeVolume& probes, int order, const glm::vec3& boxLo, const glm::vec3& boxHi, const ObjectPose& pose,
                        const ProbeLightingOptions& o) {
    if (o.samplePoints != 1 && o.samplePoints != 8)
        NIMBUS_THROW(InvalidArgument("lightObject: sample points: expected 1 or 8, got " + std::to_string(o.samplePoints)));
    checkPose(pose);
    ObjectLighting L;
    L.order = order;
    L.boxLo = boxLo;
    L.boxHi = boxHi;
    std::vector<glm::dvec3> local;
    if (o.samplePoints == 1) {
        local.push_back(0.5 * (glm::dvec3(L.boxLo) + glm::dvec3(L.boxHi)));
    } else {
        for (int c = 0; c < 8; ++c)
            local.push_back({c & 1 ? L.boxHi.x : L.boxLo.x, c & 2 ? L.boxHi.y : L.boxLo.y, c & 4 ? L.boxHi.z : L.boxLo.z});
    }
    std::vector<glm::vec3> world(std::size_t(order * order));
    for (const glm::dvec3& q : local) {
        const glm::vec3 p(pose.toWorld(q));
        L.points.push_back(p);
        probeRadianceSH(probes, p, order, o.sample, world);
        L.sh.push_back(lightingInObjectFrame(world, pose.rotation));
    }
    return L;
}

// The eight-point blend's weight of box corner c at a vertex whose place in the box is t.
float cornerWeight(std::size_t c, const glm::vec3& t) {
    return (c & 1 ? t.x : 1.0f - t.x) * (c & 2 ? t.y : 1.0f - t.y) * (c & 4 ? t.z : 1.0f - t.z);
}

glm::vec3 boxPlace(const glm::vec3& p, const glm::vec3& lo, const glm::vec3& extent) {
    glm::vec3 t(0.5f);
    for (int a = 0; a < 3; ++a)
        if (extent[a] > 0.0f) t[a] = std::clamp((p[a] - lo[a]) / extent[a], 0.0f, 1.0f);
    return t;
}

// Note [Packed shading], blended: per block, each corner's dot products in registers, then
// added with the lanes' weights; the block (at most 14 KB at order 6) stays in L1 meanwhile.
NIMBUS_CPU_CLONES
void shadeBlocksBlended(const float* data, std::size_t blocks, std::size_t n, const float* const* lighting, const float* weights, float* rgb) {
    for (std::size_t b = 0; b < blocks; ++b) {
        float acc[3][kShadeBlock] = {};
        const float* t = data + b * n * 3 * kShadeBlock;
        const float* w = weights + b * 8 * kShadeBlock;
        for (std::size_t corner = 0; corner < 8; ++corner) {
            float part[3][kShadeBlock] = {};
            for (std::size_t k = 0; k < n; ++k)
                for (std::size_t c = 0; c < 3; ++c) {
                    const float l = lighting[corner][3 * k + c];
                    const float* tc = t + (k * 3 + c) * kShadeBlock;
                    for (std::size_t i = 0; i < kShadeBlock; ++i) part[c][i] += l * tc[i];
                }
            for (std::size_t c = 0; c < 3; ++c)
                for (std::size_t i = 0; i < kShadeBlock; ++i) acc[c][i] += w[corner * kShadeBlock + i] * part[c][i];
        }
        float* o = rgb + b * 3 * kShadeBlock;
        for (std::size_t i = 0; i < kShadeBlock; ++i)
            for (std::size_t c = 0; c < 3; ++c) o[3 * i + c] = acc[c][i];
    }
}

} // namespace

ObjectLighting lightObject(const runtime::ProbeVolume& probes, const TransferField& field, const ObjectPose& pose, const ProbeLightingOptions& o) {
    if (field.vertexCount() == 0) NIMBUS_THROW(InvalidArgument("lightObject: the transfer field has no vertex"));
    const VertexBounds box = vertexBounds(field.positions);
    return lightBox(probes, field.order, box.lo, box.hi, pose, o);
}

ObjectLighting lightObject(const runtime::ProbeVolume& probes, const PackedTransfer& packed, const ObjectPose& pose, const ProbeLightingOptions& o) {
    if (packed.vertices == 0) NIMBUS_THROW(InvalidArgument("lightObject: the transfer field has no vertex"));
    return lightBox(probes, packed.order, packed.boxLo, packed.boxHi, pose, o);
}

void shade(const PackedTransfer& p, const ObjectLighting& L, std::span<glm::vec3> out) {
    const std::size_t n = std::size_t(p.coefficientCount()), v = p.vertices;
    if (L.order != p.order || L.sh.empty()) NIMBUS_THROW(InvalidArgument("prt::shade: the lighting is not of this field's order"));
    if (L.sh.size() == 1) return shade(p, L.sh.front(), out);
    if (out.size() < v) NIMBUS_THROW(InvalidArgument("prt::shade: out: expected room for " + std::to_string(v) + " vertices"));
    if (v == 0) return;
    const std::size_t blocks = (v + kShadeBlock - 1) / kShadeBlock;
    // Each lane's eight weights, block by block (zero in the padding).
    std::vector<float> weights(blocks * 8 * kShadeBlock, 0.0f);
    const glm::vec3 extent = L.boxHi - L.boxLo;
    for (std::size_t i = 0; i < v; ++i) {
        const glm::vec3 t = boxPlace(p.positions[i], L.boxLo, extent);
        for (std::size_t c = 0; c < 8; ++c) weights[(i / kShadeBlock * 8 + c) * kShadeBlock + i % kShadeBlock] = cornerWeight(c, t);
    }
    const float* lighting[8];
    for (std::size_t c = 0; c < 8; ++c) lighting[c] = &L.sh[c][0].x;
    detail::forEachBlockRun(v, out, [&](std::size_t first, std::size_t count, float* rgb) {
        shadeBlocksBlended(p.data.data() + first * n * 3 * kShadeBlock, count, n, lighting, weights.data() + first * 8 * kShadeBlock, rgb);
    });
}

void shade(const TransferField& f, const ObjectLighting& L, std::span<glm::vec3> out) {
    const std::size_t n = std::size_t(f.coefficientCount()), v = f.vertexCount();
    if (L.order != f.order || L.sh.empty()) NIMBUS_THROW(InvalidArgument("prt::shade: the lighting is not of this field's order"));
    if (L.sh.size() == 1) return shade(f, L.sh.front(), out);
    if (out.size() < v) NIMBUS_THROW(InvalidArgument("prt::shade: out: expected room for " + std::to_string(v) + " vertices"));
    const glm::vec3 extent = L.boxHi - L.boxLo;
    for (std::size_t i = 0; i < v; ++i) {
        const glm::vec3 t = boxPlace(f.positions[i], L.boxLo, extent);
        const float* tr = f.of(i);
        glm::vec3 e(0.0f);
        for (std::size_t c = 0; c < 8; ++c) {
            const float w = cornerWeight(c, t);
            const std::vector<glm::vec3>& sh = L.sh[c];
            glm::vec3 d(0.0f);
            for (std::size_t k = 0; k < n; ++k) d += glm::vec3(tr[3 * k], tr[3 * k + 1], tr[3 * k + 2]) * sh[k];
            e += w * d;
        }
        out[i] = e;
    }
}

} // namespace nimbus::prt
