// Stage: per-probe gradients (nimbus/bake/gradients.h).
#include <nimbus/bake/gradients.h>

#include <nimbus/bake/error_estimate.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/random.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/cubemap.h>

#include <glm/geometric.hpp>

#include <tbb/parallel_for.h>

#include <algorithm>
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
                            lattice::ProbeField& field, StageShare* share) {
    const auto start = std::chrono::steady_clock::now();
    const BakeOptions& o = ctx.options;
    const std::size_t n = std::size_t(field.coefficientCount());
    std::vector<std::uint64_t> rays(field.probeCapacity(), 0);
    const bool runtimeAreaLights = lattice::hasAreaLight(field.runtimeLights);
    const auto capture = [&](std::size_t i) {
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
    };
    Distribution* d = o.distribution;
    if ((!d || d->size() == 1) && !ctx.stages) {
        ctx.forEachProbe(pass, residual, capture);
    } else { // nimbus/bake/distribution.h: each rank its share, then every probe's gradient on every rank
        StageShare s = distribute(
            d, "capture gradients", shareByCost(std::vector<double>(ctx.probes.size(), 1.0), d ? d->size() : 1),
            [&](std::size_t k) { capture(ctx.probes[k]); },
            [&](std::size_t k, ByteWriter& out) {
                const std::size_t i = ctx.probes[k];
                out.put(rays[i]);
                out.putSpan(std::span<const float>(field.gradientOf(i), 9 * n));
            },
            [&](std::size_t k, ByteReader& in) {
                const std::size_t i = ctx.probes[k];
                rays[i] = in.get<std::uint64_t>();
                in.getSpan(std::span<float>(field.gradientOf(i), 9 * n));
            },
            ctx.stages);
        if (share) *share = std::move(s);
    }
    PassReport pr;
    pr.pass = pass;
    pr.residual = residual;
    for (std::size_t i : ctx.probes) pr.rays += rays[i];
    pr.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return pr;
}

// Note [Gradient keep]
// Whether a brick of level 0 keeps its gradients is measured where receivers could be: at
// kKeepPoints points drawn uniformly in the brick's cells (seeded per brick), each captured as
// a probe would be there (captureProbe: relocated out of geometry, or dropped). At each, the
// bake report's relative irradiance error along ±X, ±Y, ±Z (runtime lights included, with the
// runtime's default leak-aware sampling) of the field with every brick's gradients and with
// none, against the capture, floored at 10% of the points' mean irradiance. A brick keeps its
// gradients if they lower its points' summed error by kGradientGain of it and by
// kGradientMinGain per point; otherwise (or without a valid point) they are zeroed, which
// samples exactly as none (Note [Bounded gradients], lattice/probe_field.h). The field is left
// without gradients if, as kept, they do not lower the mean error over all the points by
// kFieldGain (their bytes and the batch kernel's speed are paid by the whole file). A brick's
// gradients also reach the cells just below its lower faces; every brick is measured with all
// the others' gradients and the decisions are applied together, so the result depends on no
// order.
namespace {
constexpr int kKeepPoints = 16;
// A brick's gradients must buy 5% of its points' error: less is within what 16 points resolve.
constexpr double kGradientGain = 0.05;
// ... and 0.1 points of relative error per point, so that a field interpolated exactly (a
// closed furnace: errors of float rounding) keeps none.
constexpr double kGradientMinGain = 1e-3;
// The field keeps any only if, as kept, they lower the mean error at all the points by 5%:
// a file with gradients holds 36 bytes per coefficient more a probe (×4 the SH) and samples
// at half the batch kernel's speed (docs/benchmarks.md), which a smaller gain does not pay for.
constexpr double kFieldGain = 0.05;
constexpr std::uint64_t kKeepKeySpace = 0xFFull << 56; // captureProbe keys apart from every level's probes
} // namespace

BakeReport::GradientKeep keepGradientsWhereTheyHelp(const CaptureContext& ctx, const lattice::ProbeField& gather, lattice::ProbeField& field) {
    BakeReport::GradientKeep out;
    out.measured = true;
    const lattice::LatticeLayout& L = field.layout;
    const std::size_t bricks = field.bricks.size();
    const std::size_t points = bricks * kKeepPoints;
    std::vector<ProbeCapture> captures(points); // an undrawn point stays invalid (flags 0)
    std::vector<AxisIrradiance> with(points), without(points);
    // The captures shared among the bake's ranks (nimbus/bake/distribution.h), then measured.
    out.share = shareCaptures(ctx, "gradient keep", points, [&](std::size_t j) {
        const std::size_t b = j / kKeepPoints;
        SplitMix64 rng(streamSeed(ctx.options.seed ^ kKeepKeySpace, j));
        glm::dvec3 u;
        for (int a = 0; a < 3; ++a) {
            const int lo = field.bricks[b][a] * lattice::kBrickSize, hi = std::min(lo + lattice::kBrickSize, L.dims[a] - 1);
            if (hi <= lo && L.dims[a] > 1) return ProbeCapture{}; // the brick holds only the lattice's last probes on this axis: no cell
            u[a] = double(lo) + rng.uniform() * double(std::max(0, hi - lo));
        }
        const glm::dvec3 pos = L.origin + u * L.spacing;
        return captureProbe(ctx, gather, pos, L.spacing, kKeepKeySpace ^ std::uint64_t(j));
    }, captures);
    tbb::parallel_for(std::size_t(0), points, [&](std::size_t j) {
        if (!(captures[j].flags & lattice::kProbeValid)) return;
        with[j] = axisIrradiance(field, captures[j], {true, true, Layer::Total});
        without[j] = axisIrradiance(field, captures[j], {false, true, Layer::Total});
    });
    auto valid = [&](std::size_t j) { return (captures[j].flags & lattice::kProbeValid) != 0; };
    const double floor = axisErrorFloor(captures, with);
    const std::size_t perBrick = lattice::kProbesPerBrick * std::size_t(field.coefficientCount()) * 9;
    std::vector<std::uint8_t> keep(bricks, 0);
    for (std::size_t b = 0; b < bricks; ++b) {
        double sumWith = 0.0, sumWithout = 0.0;
        std::size_t n = 0;
        for (std::size_t j = b * kKeepPoints; j < (b + 1) * kKeepPoints; ++j) {
            if (!valid(j)) continue;
            sumWith += axisError(with[j], floor);
            sumWithout += axisError(without[j], floor);
            ++n;
        }
        if (n == 0) continue;
        ++out.bricks;
        out.points += n;
        out.errorWith += sumWith;
        out.errorWithout += sumWithout;
        keep[b] = sumWithout - sumWith > std::max(kGradientGain * sumWithout, kGradientMinGain * double(n));
        out.kept += keep[b];
    }
    for (std::size_t b = 0; b < bricks; ++b)
        if (!keep[b]) std::fill_n(field.gradients.begin() + std::ptrdiff_t(b * perBrick), perBrick, 0.0f);
    for (std::size_t j = 0; j < points; ++j) {
        out.rays += captures[j].rays;
        if (valid(j)) out.errorKept += axisError(axisIrradiance(field, captures[j], {true, true, Layer::Total}), floor);
    }
    if (out.points > 0) {
        out.errorWith /= double(out.points);
        out.errorWithout /= double(out.points);
        out.errorKept /= double(out.points);
    }
    // The field keeps them only if they pay for themselves over it (kFieldGain).
    if (out.kept == 0 || !(out.errorKept < (1.0 - kFieldGain) * out.errorWithout)) {
        field.hasGradients = false;
        field.gradients.clear();
        out.kept = 0;
        out.errorKept = out.errorWithout;
    }
    return out;
}

} // namespace nimbus::bake
