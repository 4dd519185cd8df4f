// Stage: per-probe gradients (nimbus/bake/gradients.h).
#include <nimbus/bake/gradients.h>

#include <nimbus/core/frame.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/cubemap.h>

#include <glm/geometric.hpp>

#include <chrono>
#include <cmath>

namespace nimbus::bake {

void latticeGradients(lattice::ProbeField& field, const std::vector<std::size_t>& probes) {
    const std::size_t n = std::size_t(field.coefficientCount());
    const double spacing = field.layout.spacing;
    auto usable = [&](std::int64_t j) { return j >= 0 && (field.flags[std::size_t(j)] & (lattice::kProbeValid | lattice::kProbeFilled)); };
    for (std::size_t i : probes) {
        const glm::ivec3 p = field.probeCoord(i);
        float* g = field.gradientOf(i);
        for (int axis = 0; axis < 3; ++axis) {
            glm::ivec3 e(0);
            e[axis] = 1;
            const std::int64_t a = field.probeIndex(p + e), b = field.probeIndex(p - e);
            const bool ua = usable(a), ub = usable(b);
            if (!ua && !ub) continue;
            const float* hi = ua ? field.shOf(std::size_t(a)) : field.shOf(i);
            const float* lo = ub ? field.shOf(std::size_t(b)) : field.shOf(i);
            const double h = spacing * ((ua ? 1 : 0) + (ub ? 1 : 0));
            for (std::size_t k = 0; k < n; ++k)
                for (int ch = 0; ch < 3; ++ch)
                    g[9 * k + 3 * std::size_t(ch) + std::size_t(axis)] = float(double(hi[3 * k + std::size_t(ch)] - lo[3 * k + std::size_t(ch)]) / h);
        }
    }
}

// Note [Capture gradient] (docs/bake.md): differentiating c_i = ∫ L(p) Y_i(ω) cosθ_p / r² dA
// over the visible surface points p with respect to the probe position x gives, per texel,
//   ∇c_i = Σ_t L_t Ω_t [ −(I − ωωᵀ)∇Y_i / r + Y_i (I − ωωᵀ) n / (r cosθ_p) + 2 Y_i ω / r ],
// with cosθ_p clamped at 0.05. The tangential ∇Y_i is taken by central differences along two
// tangents of ω. Misses (the environment at infinity) have no parallax.
std::vector<glm::dvec3> captureTexelGradient(const cubemap::Capture& c, int order, int res, bool areaLightTexels) {
    const std::size_t n = std::size_t(order) * std::size_t(order);
    std::vector<double> y(n), yp(n), ym(n);
    std::vector<glm::dvec3> grad(n * 3, glm::dvec3(0.0)); // [k][channel] → xyz
    std::vector<glm::dvec3> tangential(n);
    const double eps = 1e-4;
    for (int f = 0; f < 6; ++f)
        for (int j = 0; j < res; ++j)
            for (int ii = 0; ii < res; ++ii) {
                const std::size_t t = (std::size_t(f) * std::size_t(res) + std::size_t(j)) * std::size_t(res) + std::size_t(ii);
                const double r = double(c.distance[t]);
                if (!std::isfinite(r) || r <= 0.0 || c.backFace[t]) continue;
                glm::dvec3 L(c.red[t], c.green[t], c.blue[t]);
                if (!areaLightTexels) L -= glm::dvec3(c.lightRed[t], c.lightGreen[t], c.lightBlue[t]);
                if (L == glm::dvec3(0.0)) continue;
                const glm::dvec3 w = sh::cubeTexelDirection(sh::CubeFace(f), ii, j, res);
                const glm::dvec3 nrm(c.normals[3 * t], c.normals[3 * t + 1], c.normals[3 * t + 2]);
                const double cosp = std::max(0.05, -glm::dot(nrm, w));
                const double om = sh::cubeTexelSolidAngle(ii, j, res);
                const Frame tangents = Frame::fromZ(w);
                sh::evalBasis(order, w, y);
                std::fill(tangential.begin(), tangential.end(), glm::dvec3(0.0));
                for (const glm::dvec3 tt : {tangents.x, tangents.y}) {
                    sh::evalBasis(order, w + eps * tt, yp);
                    sh::evalBasis(order, w - eps * tt, ym);
                    for (std::size_t k = 0; k < n; ++k) tangential[k] += (yp[k] - ym[k]) / (2 * eps) * tt;
                }
                const glm::dvec3 nt = nrm - glm::dot(nrm, w) * w; // (I − ωωᵀ) n
                for (std::size_t k = 0; k < n; ++k) {
                    const glm::dvec3 dk = (-tangential[k] + y[k] * nt / cosp + 2.0 * y[k] * w) / r;
                    for (int ch = 0; ch < 3; ++ch) grad[k * 3 + std::size_t(ch)] += L[ch] * om * dk;
                }
            }
    return grad;
}

void addDeltaLightGradient(const scene::RayTracer& tracer, const glm::dvec3& pos, int order, double h, std::vector<glm::dvec3>& grad) {
    const std::size_t n = std::size_t(order) * std::size_t(order);
    for (int axis = 0; axis < 3; ++axis) {
        glm::dvec3 e(0.0);
        e[axis] = h;
        const sh::RadianceSH a = cubemap::analyticLightsSH(tracer, pos + e, order, false);
        const sh::RadianceSH b = cubemap::analyticLightsSH(tracer, pos - e, order, false);
        for (std::size_t k = 0; k < n; ++k)
            for (int ch = 0; ch < 3; ++ch) grad[k * 3 + std::size_t(ch)][axis] += (a[k][ch] - b[k][ch]) / (2 * h);
    }
}

PassReport captureGradients(const CaptureContext& ctx, const cubemap::SurfaceRadiance& bounce, int pass, double residual,
                            lattice::ProbeField& field) {
    const auto start = std::chrono::steady_clock::now();
    const BakeOptions& o = ctx.options;
    const std::size_t n = std::size_t(field.coefficientCount());
    std::vector<std::uint64_t> rays(field.probeCapacity(), 0);
    const bool runtimeAreaLights = lattice::hasAreaLight(field.runtimeLights);
    ctx.forEachProbe(pass, residual, [&](std::size_t i) {
        if (!(field.flags[i] & lattice::kProbeValid)) return;
        const glm::dvec3 pos = probePosition(field, i);
        const cubemap::Capture c = cubemap::renderCubeMap(ctx.tracer, pos, bounce, ctx.captureOptions(i, true));
        rays[i] = c.rays;
        // A runtime area light is not in the SH, so its texels' parallax must not be in the
        // gradient (a baked one's stays: today's approximation of its sampled SH's gradient; in
        // a scene with both, the baked ones' is then left out too).
        std::vector<glm::dvec3> grad = captureTexelGradient(c, o.order, o.cubeRes, !runtimeAreaLights);
        addDeltaLightGradient(ctx.tracer, pos, o.order, 0.01 * o.spacing, grad);
        float* g = field.gradientOf(i);
        for (std::size_t k = 0; k < n; ++k)
            for (int ch = 0; ch < 3; ++ch)
                for (int axis = 0; axis < 3; ++axis) g[9 * k + 3 * std::size_t(ch) + std::size_t(axis)] = float(grad[k * 3 + std::size_t(ch)][axis]);
    });
    PassReport pr;
    pr.pass = pass;
    pr.residual = residual;
    for (std::size_t i : ctx.probes) pr.rays += rays[i];
    pr.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return pr;
}

} // namespace nimbus::bake
