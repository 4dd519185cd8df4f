// Trilinear, gradient-extrapolated and leak-aware sampling of a baked probe field, with its
// light layers (nimbus/bake/sample.h).
#include <nimbus/bake/sample.h>

#include <nimbus/bake/capture_pass.h>
#include <nimbus/lattice/leak_weights.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>

#include <glm/geometric.hpp>

#include <nimbus/core/limits.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <span>

namespace nimbus::bake {

namespace {

// The usable corners of the cell of level field `f` around a point (sampleCorners).
SampleCorners corners(const lattice::ProbeField& f, const glm::dvec3& pos, const glm::dvec3& normal, const SampleOptions& o) {
    const lattice::LatticeLayout& L = f.layout;
    glm::ivec3 base;
    glm::dvec3 frac, clamped; // outside the lattice everything (gradients, leak weights) uses
    for (int a = 0; a < 3; ++a) { // the position clamped to it
        const double g = std::clamp((pos[a] - L.origin[a]) / L.spacing, 0.0, double(L.dims[a] - 1));
        clamped[a] = L.origin[a] + g * L.spacing;
        base[a] = std::min(int(std::floor(g)), std::max(0, L.dims[a] - 2));
        frac[a] = L.dims[a] == 1 ? 0.0 : g - base[a];
    }
    const bool leak = o.leakAware && f.hasDistances;
    const double nlen = glm::length(normal);
    std::int64_t cornerIndex[8];
    f.cornerProbes(base, lattice::ProbeField::usableFlags(leak), cornerIndex);
    SampleCorners out;
    out.field = &f;
    for (int c = 0; c < 8; ++c)
        if (cornerIndex[c] >= 0) out.cell[out.cellCount++] = std::size_t(cornerIndex[c]);
    double wsum = 0.0, lsum = 0.0, seen = 0.0, trilinear = 0.0;
    // Two rounds at most: the trilinear weights, and — if every usable corner had zero weight
    // (a point exactly on the far face of a cell whose near corners are invalid) — equal
    // weights over the usable corners.
    for (int round = 0; round < 2 && wsum <= 0.0; ++round) {
        out.count = 0;
        lsum = seen = trilinear = 0.0;
        for (int c = 0; c < 8; ++c) {
            const glm::ivec3 corner(c & 1, (c >> 1) & 1, (c >> 2) & 1);
            const glm::ivec3 p = base + corner;
            const std::int64_t idx = cornerIndex[c];
            if (idx < 0) continue;
            const std::size_t i = std::size_t(idx);
            double w = 1.0;
            if (round == 0)
                for (int a = 0; a < 3; ++a) w *= corner[a] ? frac[a] : 1.0 - frac[a];
            if (w <= 0.0) continue;
            const double wt = w;
            double wl = w, visible = 1.0; // without the normal term (Note [Light weights])
            const glm::dvec3 probePos = L.position(p) + glm::dvec3(glm::vec3(f.offsets[3 * i], f.offsets[3 * i + 1], f.offsets[3 * i + 2]));
            if (leak) {
                // DDGI-style weights (Majercik et al. 2019): a wrapped normal term and Chebyshev's
                // bound on the chance that the probe sees the point, from the probe's hit-distance
                // mean and variance towards the point.
                const glm::dvec3 d = clamped - probePos;
                const double dist = glm::length(d);
                if (dist > lattice::kLeakCoincident * L.spacing) { // closer: the probe is at the point (as the runtime)
                    const glm::dvec3 dir = d / dist;
                    if (nlen > 0.0) {
                        const double wrap = 0.5 * (glm::dot(-dir, normal / nlen) + 1.0);
                        w *= wrap * wrap + lattice::kLeakWrapBias;
                    }
                    const int bin = lattice::distanceBin(dir);
                    const double mean = double(f.distances[i * lattice::kDistanceBins * 2 + std::size_t(bin) * 2]);
                    const double mean2 = double(f.distances[i * lattice::kDistanceBins * 2 + std::size_t(bin) * 2 + 1]);
                    if (dist > mean) {
                        const double var = std::max(mean2 - mean * mean, lattice::kLeakVarianceFloor * L.spacing * L.spacing);
                        const double cheb = var / (var + (dist - mean) * (dist - mean));
                        visible = lattice::leakChebyshevPower(cheb);
                        w *= std::max(visible, lattice::kLeakChebyshevFloor);
                        wl *= std::max(visible, lattice::kLeakChebyshevFloor);
                    }
                }
                w = std::max(w, lattice::kLeakWeightFloor);
                wl = std::max(wl, lattice::kLeakWeightFloor);
            }
            seen += wt * visible;
            trilinear += wt;
            out.index[out.count] = i;
            out.weight[out.count] = w;
            out.lightWeight[out.count] = wl;
            lsum += wl;
            out.offset[out.count] = clamped - probePos;
            ++out.count;
            wsum += w;
        }
    }
    for (int c = 0; c < out.count; ++c) out.weight[c] /= wsum, out.lightWeight[c] /= lsum;
    if (trilinear > 0.0) out.seen = seen / trilinear;
    return out;
}

// The probes' own SH (the baked layer), or with `sky` their sky layer, at the corners'
// weights, added into `acc` (n² RGB, zeroed by the caller).
void accumulateSH(const lattice::ProbeField& f, const SampleCorners& cs, bool useGradients, bool sky, glm::dvec3* acc, bool bounded = true) {
    const int n = f.coefficientCount();
    // Note [Bounded gradients]: each coefficient's range over the cell's usable corners.
    double lo[3 * kMaxFileOrder * kMaxFileOrder], hi[3 * kMaxFileOrder * kMaxFileOrder];
    const bool clamp = useGradients && bounded && cs.cellCount > 0;
    if (clamp) lattice::coefficientRange(f, cs.cell, cs.cellCount, lo, hi);
    for (int c = 0; c < cs.count; ++c) {
        const std::size_t i = cs.index[c];
        const double w = cs.weight[c];
        const float* s = sky ? f.skyOf(i) : f.shOf(i);
        const float* g = useGradients ? f.gradientOf(i) : nullptr;
        const glm::dvec3 dx = cs.offset[c];
        for (int k = 0; k < n; ++k)
            for (int ch = 0; ch < 3; ++ch) {
                double v = double(s[3 * k + ch]);
                if (g) {
                    v += double(g[9 * k + 3 * ch]) * dx.x + double(g[9 * k + 3 * ch + 1]) * dx.y + double(g[9 * k + 3 * ch + 2]) * dx.z;
                    if (clamp) v = std::clamp(v, lo[3 * k + ch], hi[3 * k + ch]);
                }
                acc[k][ch] += w * v;
            }
    }
}

sh::RadianceSH bakedSH(const lattice::ProbeField& f, const SampleCorners& cs, bool useGradients, bool sky = false, bool bounded = true) {
    sh::RadianceSH out(f.order);
    accumulateSH(f, cs, useGradients, sky, out.coefficients().data(), bounded);
    return out;
}

double edgeDistanceAt(const lattice::ProbeField& f, const SampleCorners& cs, std::size_t light) {
    double d = 0.0;
    for (int c = 0; c < cs.count; ++c) d += cs.lightWeight[c] * double(f.edgeDistanceOf(cs.index[c])[light]);
    return d;
}

// A light's visibility at the corners' weights: through the blended shadow-edge distance where
// the file has them (lattice/runtime_light.h, Note [Shadow edges]; `ramp` from the whole
// field's finest spacing), else the blended fraction.
double visibilityAt(const lattice::ProbeField& f, const SampleCorners& cs, std::size_t light, double ramp) {
    if (f.hasEdgeDistances && lattice::hasShadowEdge(f.runtimeLights[light].type))
        return double(lattice::edgeVisibility(float(edgeDistanceAt(f, cs, light)), float(ramp)));
    double v = 0.0;
    for (int c = 0; c < cs.count; ++c) v += cs.lightWeight[c] * double(f.visibilityOf(cs.index[c])[light]);
    return v;
}

double edgeRamp(const lattice::ProbeField& field) { return double(lattice::kShadowEdgeRamp) * field.finestSpacing(); }

} // namespace

SampleCorners sampleCorners(const lattice::ProbeField& field, const glm::dvec3& pos, const glm::dvec3& normal, const SampleOptions& o) {
    return corners(field.level(field.levelAt(pos)), pos, normal, o); // the finest level refined at the point
}

sh::RadianceSH sampleRadiance(const lattice::ProbeField& field, const glm::dvec3& pos, const glm::dvec3& normal, const SampleOptions& o) {
    const lattice::ProbeField& f = field.level(field.levelAt(pos)); // the finest level refined at the point
    const SampleCorners cs = corners(f, pos, normal, o);
    sh::RadianceSH out = bakedSH(f, cs, o.gradients && f.hasGradients, false, o.boundedGradients);
    if (o.layer == Layer::Total && !f.runtimeLights.empty()) {
        std::vector<double> y(out.size());
        for (std::size_t l = 0; l < f.runtimeLights.size(); ++l) {
            const lattice::Incident in = lattice::incidentLight(f.runtimeLights[l], glm::vec3(pos));
            sh::evalBasis(f.order, glm::dvec3(in.towards), y);
            const glm::dvec3 e = visibilityAt(f, cs, l, edgeRamp(field)) * glm::dvec3(in.irradiance);
            for (std::size_t k = 0; k < out.size(); ++k) out[k] += y[k] * e;
        }
    }
    return out;
}

glm::dvec3 sampleIrradiance(const lattice::ProbeField& field, const glm::dvec3& pos, const glm::dvec3& normal, const SampleOptions& o) {
    const lattice::ProbeField& f = field.level(field.levelAt(pos)); // the finest level refined at the point
    return cornerIrradiance(field, corners(f, pos, normal, o), pos, normal, o);
}

glm::dvec3 cornerIrradiance(const lattice::ProbeField& field, const SampleCorners& cs, const glm::dvec3& pos, const glm::dvec3& normal,
                            const SampleOptions& o) {
    const lattice::ProbeField& f = *cs.field;
    // sh::irradiance(bakedSH(…), normal) with the same operations in the same order (so the
    // same bits) on the stack: the bounce passes call this for every surface hit.
    const int count = f.coefficientCount();
    glm::dvec3 acc[kMaxFileOrder * kMaxFileOrder];
    for (int k = 0; k < count; ++k) acc[k] = glm::dvec3(0.0);
    accumulateSH(f, cs, o.gradients && f.hasGradients, false, acc, o.boundedGradients);
    double y[kMaxFileOrder * kMaxFileOrder];
    sh::evalBasis(f.order, normal, std::span<double>(y, std::size_t(count)));
    static const std::array<double, kMaxFileOrder * kMaxFileOrder> cosine = [] {
        std::array<double, kMaxFileOrder * kMaxFileOrder> a{};
        for (std::size_t k = 0; k < a.size(); ++k) a[k] = sh::clampedCosineCoefficient(sh::bandOf(int(k)));
        return a;
    }();
    glm::dvec3 e(0.0);
    for (int k = 0; k < count; ++k) e += acc[k] * cosine[std::size_t(k)] * y[k];
    if (o.layer == Layer::Total) {
        const double len = glm::length(normal);
        const glm::vec3 n = len > 0.0 ? glm::vec3(normal / len) : glm::vec3(0.0f, 1.0f, 0.0f);
        for (std::size_t l = 0; l < f.runtimeLights.size(); ++l)
            e += visibilityAt(f, cs, l, edgeRamp(field)) * glm::dvec3(lattice::directIrradiance(f.runtimeLights[l], glm::vec3(pos), n));
    }
    return e;
}

sh::RadianceSH sampleSky(const lattice::ProbeField& field, const glm::dvec3& pos, const glm::dvec3& normal, const SampleOptions& o) {
    const lattice::ProbeField& f = field.level(field.levelAt(pos)); // the finest level refined at the point
    if (!f.hasSky) return sh::RadianceSH(f.order);
    return bakedSH(f, corners(f, pos, normal, o), false, true);
}

std::vector<double> sampleVisibility(const lattice::ProbeField& field, const glm::dvec3& pos, const glm::dvec3& normal, const SampleOptions& o) {
    const lattice::ProbeField& f = field.level(field.levelAt(pos)); // the finest level refined at the point
    const SampleCorners cs = corners(f, pos, normal, o);
    std::vector<double> out(f.runtimeLights.size());
    for (std::size_t l = 0; l < out.size(); ++l) out[l] = visibilityAt(f, cs, l, edgeRamp(field));
    return out;
}

std::vector<double> sampleEdgeDistance(const lattice::ProbeField& field, const glm::dvec3& pos, const glm::dvec3& normal, const SampleOptions& o) {
    const lattice::ProbeField& f = field.level(field.levelAt(pos)); // the finest level refined at the point
    std::vector<double> out(f.runtimeLights.size(), 0.0);
    if (!f.hasEdgeDistances) return out;
    const SampleCorners cs = corners(f, pos, normal, o);
    for (std::size_t l = 0; l < out.size(); ++l) out[l] = edgeDistanceAt(f, cs, l);
    return out;
}

bool seesProbe(const scene::RayTracer& tracer, const lattice::ProbeField& level, std::size_t index, const glm::dvec3& pos) {
    const glm::dvec3 probe = probePosition(level, index); // its capture point
    if (!(glm::length(probe - pos) > 0.0)) return true;
    // A hit within this fraction of either end is the point's or the probe's own surface.
    constexpr float kEnds = 1e-4f;
    const scene::Ray ray{glm::vec3(pos), glm::vec3(probe - pos), kEnds, 1.0f - kEnds};
    return !tracer.occluded(ray);
}

SampleCorners seenCorners(const scene::RayTracer& tracer, const lattice::ProbeField& field, const glm::dvec3& pos) {
    SampleCorners cs = sampleCorners(field, pos, glm::dvec3(0.0), SampleOptions{false, false});
    double seen[8], sum = 0.0;
    for (int c = 0; c < cs.count; ++c) {
        seen[c] = seesProbe(tracer, *cs.field, cs.index[c], pos) ? cs.weight[c] : 0.0;
        sum += seen[c];
    }
    if (sum > 0.0)
        for (int c = 0; c < cs.count; ++c) cs.weight[c] = cs.lightWeight[c] = seen[c] / sum;
    return cs;
}

CornerValues cornerValues(const lattice::ProbeField& field, const SampleCorners& cs) {
    const lattice::ProbeField& f = *cs.field;
    CornerValues out;
    out.sh = bakedSH(f, cs, false);
    out.sky = f.hasSky ? bakedSH(f, cs, false, true) : sh::RadianceSH(f.order);
    for (std::size_t l = 0; l < f.runtimeLights.size(); ++l) {
        out.visibility.push_back(visibilityAt(f, cs, l, edgeRamp(field)));
        out.edgeDistance.push_back(f.hasEdgeDistances ? edgeDistanceAt(f, cs, l) : 0.0);
    }
    return out;
}

} // namespace nimbus::bake
