#include <nimbus/runtime/probe_volume.h>

#include <nimbus/core/constants.h>
#include <nimbus/core/cpu_dispatch.h>
#include <nimbus/core/error.h>
#include <nimbus/lattice/leak_weights.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <new>

namespace nimbus::runtime {

namespace {
// The leak-aware weights' constants in float (nimbus/lattice/leak_weights.h); each converts
// exactly to the float literal the kernels used before they were shared.
constexpr float kCoincident = float(lattice::kLeakCoincident);
constexpr float kWrapBias = float(lattice::kLeakWrapBias);
constexpr float kVarianceFloor = float(lattice::kLeakVarianceFloor);
constexpr float kChebyshevFloor = float(lattice::kLeakChebyshevFloor);
constexpr float kWeightFloor = float(lattice::kLeakWeightFloor);
static_assert(kCoincident == 1e-3f && kWrapBias == 0.2f && kVarianceFloor == 1e-4f && kChebyshevFloor == 1e-4f &&
              kWeightFloor == 1e-8f);

// Visibility and normal factor of one probe for one point (the DDGI-style weight of
// radianceSH(), before the trilinear weight); `visible` receives the visibility factor alone,
// what the runtime lights' visibility is weighted with (Note [Light weights] in
// lattice/leak_weights.h).
inline float leakFactor(const lattice::ProbeField& f, std::size_t i, const glm::vec3& dx, const glm::vec3& normal, float& visible) {
    visible = 1.0f;
    const float dist = glm::length(dx);
    if (!(dist > kCoincident * float(f.layout.spacing))) return 1.0f;
    const glm::vec3 dir = dx / dist;
    float w = 1.0f;
    const float nlen = glm::length(normal);
    if (nlen > 0.0f) {
        const float wrap = 0.5f * (glm::dot(-dir, normal / nlen) + 1.0f);
        w *= wrap * wrap + kWrapBias;
    }
    const int bin = lattice::distanceBin(glm::dvec3(dir));
    const float mean = f.distances[i * lattice::kDistanceBins * 2 + std::size_t(bin) * 2];
    const float mean2 = f.distances[i * lattice::kDistanceBins * 2 + std::size_t(bin) * 2 + 1];
    if (dist > mean) {
        const double spacing = f.layout.spacing;
        const float var = std::max(mean2 - mean * mean, kVarianceFloor * float(spacing * spacing));
        const float cheb = var / (var + (dist - mean) * (dist - mean));
        visible = std::max(lattice::leakChebyshevPower(cheb), kChebyshevFloor);
        w *= visible;
    }
    return w;
}
} // namespace

namespace {
// Per allocated brick of `f`, the slots of the 8 bricks at +(0|1, 0|1, 0|1) (itself first; −1
// when unallocated or outside).
Array<std::int32_t> brickNeighbours(const lattice::ProbeField& f) {
    const glm::ivec3 bd = f.layout.brickDims();
    Array<std::int32_t> out(f.bricks.size() * 8);
    for (std::size_t slot = 0; slot < f.bricks.size(); ++slot)
        for (int c = 0; c < 8; ++c) {
            const glm::ivec3 b = f.bricks[slot] + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
            const bool inside = b.x < bd.x && b.y < bd.y && b.z < bd.z;
            out[slot * 8 + std::size_t(c)] = inside ? f.brickTable[lattice::LatticeLayout::brickIndex(b, bd)] : -1;
        }
    return out;
}
} // namespace

std::size_t ProbeVolume::levelAt(const glm::vec3& p) const {
    // The page table first: the level-0 cell's level when all of it is one level.
    if (!mCellLevel.empty()) {
        const lattice::LatticeLayout& L0 = mField.layout;
        const float invH = mPageInvSpacing;
        std::size_t index = 0, stride = 1;
        bool inside = true;
        for (int a = 0; a < 3 && inside; ++a) {
            const float g = (p[a] - mPageOrigin[a]) * invH;
            inside = g >= 0.0f && g < float(L0.dims[a] - 1);
            if (inside) index += stride * std::size_t(int(g));
            stride *= std::size_t(L0.dims[a] - 1);
        }
        if (inside && mCellLevel[index] != kMixedCell) return mCellLevel[index];
    }
    // lattice::ProbeField::levelAt<glm::vec3> with its per-level constants precomputed: the
    // same float operations, so the same level for every point.
    for (std::size_t k = mLevelLookup.size(); k >= 1; --k) {
        const LevelLookup& L = mLevelLookup[k - 1];
        glm::ivec3 base;
        bool inside = true;
        for (int a = 0; a < 3 && inside; ++a) {
            const float g = (p[a] - L.origin[a]) * L.invSpacing;
            inside = g >= -L.edge && g <= L.last[a];
            if (inside) base[a] = std::min(int(std::max(g, 0.0f)), L.maxBase[a]);
        }
        if (!inside) continue;
        const glm::ivec3 b = base / lattice::kBrickSize, l = base % lattice::kBrickSize;
        const lattice::ProbeField& f = mField.levels[k - 1];
        const std::int32_t slot = f.brickTable[lattice::LatticeLayout::brickIndex(b, L.brickDims)];
        if (slot >= 0 && (f.flags[std::size_t(slot) * lattice::kProbesPerBrick + std::size_t(l.x + lattice::kBrickSize * (l.y + lattice::kBrickSize * l.z))] &
                          lattice::kProbeRefined))
            return k;
    }
    return 0;
}

ProbeVolume::ProbeVolume(lattice::ProbeField field) : mField(std::move(field)) {
    if (mField.order < 1 || mField.order > kMaxRuntimeOrder) // the kernels' stack buffers
        NIMBUS_THROW(InvalidArgument("ProbeVolume: field.order: expected 1 to " + std::to_string(kMaxRuntimeOrder) + ", got " +
                                     std::to_string(mField.order)));
    const int n = mField.coefficientCount();
    mFallback.assign(std::size_t(n), glm::vec3(0.0f));
    for (int i = 0; i < n; ++i) mIrradianceScale.push_back(float(sh::clampedCosineCoefficient(sh::bandOf(i))));
    for (std::size_t k = 0; k <= mField.levels.size(); ++k) mBrickNeighbours.push_back(brickNeighbours(mField.level(k)));
    for (const lattice::ProbeField& l : mField.levels) {
        LevelLookup L;
        L.origin = glm::vec3(float(l.layout.origin.x), float(l.layout.origin.y), float(l.layout.origin.z));
        L.invSpacing = float(1.0 / l.layout.spacing);
        L.edge = float(lattice::kLevelEdge);
        for (int a = 0; a < 3; ++a) {
            L.last[a] = float(l.layout.dims[a] - 1) + float(lattice::kLevelEdge);
            L.maxBase[a] = std::max(0, l.layout.dims[a] - 2);
        }
        L.brickDims = l.layout.brickDims();
        mLevelLookup.push_back(L);
    }
    if (!mLevelLookup.empty()) {
        mPageOrigin = glm::vec3(float(mField.layout.origin.x), float(mField.layout.origin.y), float(mField.layout.origin.z));
        mPageInvSpacing = mLevelLookup[0].invSpacing * 0.5f; // level 1's is exactly twice level 0's
    }
    // The page table: per level-0 cell, the level every point of it samples, or kMixedCell.
    // A cell is level k when all its 8^k cells of level k are refined and none of a finer
    // level; counted from the refined flags. Built only for lattices up to kMaxPageTable cells.
    const glm::ivec3 cells = glm::max(mField.layout.dims - 1, glm::ivec3(0));
    const std::uint64_t cellCount = std::uint64_t(cells.x) * std::uint64_t(cells.y) * std::uint64_t(cells.z);
    if (!mField.levels.empty() && cellCount > 0 && cellCount <= kMaxPageTable) {
        Array<Array<std::uint16_t>> refined(mField.levels.size(), Array<std::uint16_t>(cellCount, 0));
        for (std::size_t k = 1; k <= mField.levels.size(); ++k) {
            const lattice::ProbeField& l = mField.levels[k - 1];
            for (std::size_t i = 0; i < l.probeCapacity(); ++i) {
                if (!(l.flags[i] & lattice::kProbeRefined) || !l.inLattice(i)) continue;
                // The level-0 cell of level k's cell: (j − shift) / 2^k, rounded down. Cells of
                // the half cells beyond level 0's outer probes (levelsSpanCells) have none.
                const glm::ivec3 j = l.probeCoord(i) - glm::ivec3(mField.levelShift(int(k)));
                if (glm::any(glm::lessThan(j, glm::ivec3(0)))) continue;
                const glm::ivec3 c = j >> int(k);
                if (glm::any(glm::greaterThanEqual(c, cells))) continue;
                ++refined[k - 1][std::size_t(c.x) + std::size_t(cells.x) * (std::size_t(c.y) + std::size_t(cells.y) * std::size_t(c.z))];
            }
        }
        mCellLevel.assign(cellCount, 0);
        for (std::size_t c = 0; c < cellCount; ++c) {
            std::size_t deepest = 0;
            for (std::size_t k = 1; k <= mField.levels.size(); ++k)
                if (refined[k - 1][c] > 0) deepest = k;
            if (deepest > 0) mCellLevel[c] = refined[deepest - 1][c] == std::uint16_t(1u << (3 * deepest)) ? std::uint8_t(deepest) : kMixedCell;
        }
    }
    if (mField.hasSky) mBakedSH = lattice::levelSH(mField);
    shiftToLattice();
}

void ProbeVolume::shiftToLattice() {
    if (!mField.hasGradients) return;
    const int n = mField.coefficientCount();
    mShAtLattice = mField.sh;
    for (std::size_t i = 0; i < mField.probeCapacity(); ++i) {
        const float* o = &mField.offsets[3 * i];
        if (o[0] == 0.0f && o[1] == 0.0f && o[2] == 0.0f) continue;
        const float* g = mField.gradientOf(i);
        float* k = mShAtLattice.data() + i * std::size_t(n) * 3;
        for (int j = 0; j < 3 * n; ++j) k[j] -= g[3 * j] * o[0] + g[3 * j + 1] * o[1] + g[3 * j + 2] * o[2];
    }
}

void ProbeVolume::relightSky(const glm::vec3& scale) {
    if (!mField.hasSky) NIMBUS_THROW(InvalidArgument("ProbeVolume::relightSky: the probe file has no sky layer (bake it with the environment's \"bake\": \"layer\")"));
    lattice::relightSky(mField, mBakedSH, scale);
    mSkyScale = scale;
    shiftToLattice();
}

std::size_t ProbeVolume::bytes() const {
    std::size_t neighbours = 0;
    for (const Array<std::int32_t>& t : mBrickNeighbours) neighbours += t.size();
    std::size_t baked = 0;
    for (const Array<float>& s : mBakedSH) baked += s.size();
    return mField.bytes() + sizeof(float) * (mShAtLattice.size() + baked) + sizeof(std::int32_t) * neighbours + sizeof(glm::vec3) * mFallback.size() +
           sizeof(float) * mIrradianceScale.size();
}

ProbeVolume ProbeVolume::load(const std::filesystem::path& file) { return ProbeVolume(lattice::readProbeFile(file)); }

ProbeVolume ProbeVolume::fromBytes(std::span<const std::uint8_t> bytes, const std::string& name) {
    return ProbeVolume(lattice::parseProbeFile(bytes, name));
}

namespace {
// The volume `parse` gives, or its message. With exceptions, anything thrown on the way
// (running out of memory) becomes the message too; without, that terminates, as it does in
// the standard library.
template <class Parse>
LoadResult loadWith([[maybe_unused]] const std::string& name, Parse&& parse) noexcept {
    LoadResult r;
#if NIMBUS_EXCEPTIONS
    try {
#endif
        lattice::ParseResult parsed = parse();
        if (parsed)
            r.volume.emplace(std::move(*parsed.field));
        else
            r.error = std::move(parsed.error);
#if NIMBUS_EXCEPTIONS
    } catch (const std::bad_alloc&) {
        r.volume.reset();
        r.error = name + ": out of memory (the allocator refused a block; nimbus/core/allocator.h)";
    } catch (const std::exception& e) {
        r.volume.reset();
        r.error = e.what();
    } catch (...) {
        r.volume.reset();
        r.error = "ProbeVolume: an unknown error";
    }
#endif
    return r;
}
} // namespace

LoadResult ProbeVolume::tryLoad(const std::filesystem::path& file) noexcept {
    return loadWith(file.string(), [&] { return lattice::tryReadProbeFile(file); });
}

LoadResult ProbeVolume::tryFromBytes(std::span<const std::uint8_t> bytes, const std::string& name) noexcept {
    return loadWith(name, [&] { return lattice::tryParseProbeFile(bytes, name); });
}

void ProbeVolume::setFallback(std::vector<glm::vec3> sh) {
    if (sh.size() != std::size_t(mField.coefficientCount()))
        NIMBUS_THROW(InvalidArgument("ProbeVolume::setFallback: expected " + std::to_string(mField.coefficientCount()) +
                                     " coefficients, got " + std::to_string(sh.size())));
    mFallback.assign(sh.begin(), sh.end());
}

struct ProbeVolume::Corners {
    const lattice::ProbeField* field = nullptr; // the level sampled (ProbeField::levelAt)
    int count = 0;
    std::size_t index[8];
    float weight[8];    // normalised
    float lightWeight[8]; // normalised, without the normal term: the runtime lights' (Note [Light weights])
    glm::vec3 offset[8]; // from the corner's capture point to the clamped position [m]
    int cellCount = 0;   // every usable corner of the cell, weighted or not: the gradient
    std::size_t cell[8]; // limiter's range (Note [Bounded gradients] in lattice/probe_field.h)
    float fade = 0.0f;  // with Outside::Fade: how far towards the fallback, in [0, 1]
};

float ProbeVolume::visibilityAt(const Corners& cs, std::size_t light) const {
    const lattice::ProbeField& f = *cs.field;
    if (f.hasEdgeDistances && lattice::hasShadowEdge(f.runtimeLights[light].type)) { // Note [Shadow edges]
        float d = 0.0f;
        for (int c = 0; c < cs.count; ++c) d += cs.lightWeight[c] * f.edgeDistanceOf(cs.index[c])[light];
        return lattice::edgeVisibility(d, lattice::kShadowEdgeRamp * float(mField.finestSpacing()));
    }
    float v = 0.0f;
    for (int c = 0; c < cs.count; ++c) v += cs.lightWeight[c] * f.visibilityOf(cs.index[c])[light];
    return v;
}

ProbeVolume::Corners ProbeVolume::corners(const glm::vec3& pos, const glm::vec3& normal, const SampleOptions& o) const {
    const lattice::ProbeField& f = mField.level(levelAt(pos));
    const lattice::LatticeLayout& L = f.layout;
    // The same float arithmetic as the batch kernel, so that both pick the same cell.
    const float h = float(L.spacing), invH = float(1.0 / L.spacing);
    const glm::vec3 origin(L.origin);
    glm::ivec3 base;
    glm::vec3 frac;
    float outsideDistance = 0.0f;
    for (int a = 0; a < 3; ++a) {
        const float raw = (pos[a] - origin[a]) * invH;
        const float g = std::min(raw > 0.0f ? raw : 0.0f, float(L.dims[a] - 1)); // NaN → 0
        outsideDistance = std::max(outsideDistance, std::abs(raw - g) * h);
        base[a] = std::min(int(g), std::max(0, L.dims[a] - 2));
        frac[a] = L.dims[a] == 1 ? 0.0f : g - float(base[a]);
    }
    // Outside the lattice, gradients and leak weights use the position clamped to it.
    const glm::vec3 cellPos = origin + h * glm::vec3(base);
    const glm::vec3 clamped = cellPos + frac * h;
    const bool leak = o.leakAware && f.hasDistances;
    const std::uint8_t usable = lattice::ProbeField::usableFlags(leak);
    Corners cs;
    cs.field = &f;
    for (int c = 0; c < 8; ++c)
        if (const std::int64_t idx = f.cornerProbe(base, c, usable); idx >= 0) cs.cell[cs.cellCount++] = std::size_t(idx);
    float wsum = 0.0f, lsum = 0.0f;
    for (int round = 0; round < 2 && wsum <= 0.0f; ++round) {
        cs.count = 0;
        lsum = 0.0f;
        for (int c = 0; c < 8; ++c) {
            const glm::ivec3 corner(c & 1, (c >> 1) & 1, (c >> 2) & 1);
            const std::int64_t idx = f.cornerProbe(base, c, usable);
            if (idx < 0) continue;
            const std::size_t i = std::size_t(idx);
            float w = 1.0f;
            if (round == 0)
                for (int a = 0; a < 3; ++a) w *= corner[a] ? frac[a] : 1.0f - frac[a];
            if (w <= 0.0f) continue;
            float wl = w;
            const glm::vec3 probePos = cellPos + h * glm::vec3(corner) + glm::vec3(f.offsets[3 * i], f.offsets[3 * i + 1], f.offsets[3 * i + 2]);
            const glm::vec3 dx = clamped - probePos;
            if (leak) {
                float visible;
                w *= leakFactor(f, i, dx, normal, visible);
                wl *= visible;
                w = std::max(w, kWeightFloor);
                wl = std::max(wl, kWeightFloor);
            }
            cs.index[cs.count] = i;
            cs.weight[cs.count] = w;
            cs.lightWeight[cs.count] = wl;
            lsum += wl;
            cs.offset[cs.count] = dx;
            ++cs.count;
            wsum += w;
        }
    }
    for (int c = 0; c < cs.count; ++c) cs.weight[c] /= wsum, cs.lightWeight[c] /= lsum;
    if (o.outside == Outside::Fade && outsideDistance > 0.0f)
        cs.fade = o.fadeDistance > 0.0f ? std::min(1.0f, outsideDistance / o.fadeDistance) : 1.0f;
    return cs;
}

void ProbeVolume::radianceSH(const glm::vec3& pos, const glm::vec3& normal, const SampleOptions& o, std::span<glm::vec3> out) const {
    const lattice::ProbeField& f = mField;
    const int n = f.coefficientCount();
    for (int k = 0; k < n; ++k) out[std::size_t(k)] = glm::vec3(0.0f);
    const Corners cs = corners(pos, normal, o);
    const bool useGradients = o.gradients && cs.field->hasGradients;
    // Note [Bounded gradients]: each coefficient's range over the cell's usable corners.
    float lo[3 * kMaxRuntimeCoefficients], hi[3 * kMaxRuntimeCoefficients];
    if (useGradients && cs.cellCount > 0) lattice::coefficientRange(*cs.field, cs.cell, cs.cellCount, lo, hi);
    for (int c = 0; c < cs.count; ++c) {
        const float w = cs.weight[c];
        const glm::vec3 dx = cs.offset[c];
        const float* s = cs.field->shOf(cs.index[c]);
        const float* g = useGradients ? cs.field->gradientOf(cs.index[c]) : nullptr;
        for (int k = 0; k < n; ++k) {
            glm::vec3 v(s[3 * k], s[3 * k + 1], s[3 * k + 2]);
            if (g)
                for (int ch = 0; ch < 3; ++ch) { // cellCount ≥ count > 0: the range is set
                    v[ch] += g[9 * k + 3 * ch] * dx.x + g[9 * k + 3 * ch + 1] * dx.y + g[9 * k + 3 * ch + 2] * dx.z;
                    v[ch] = std::clamp(v[ch], lo[3 * k + ch], hi[3 * k + ch]);
                }
            out[std::size_t(k)] += w * v;
        }
    }
    if (o.layer == Layer::Total && !f.runtimeLights.empty()) {
        double y[kMaxRuntimeCoefficients];
        for (std::size_t l = 0; l < f.runtimeLights.size(); ++l) {
            const lattice::Incident in = lattice::incidentLight(f.runtimeLights[l], pos);
            const float v = visibilityAt(cs, l);
            sh::evalBasis(f.order, glm::dvec3(in.towards), std::span<double>(y, std::size_t(n)));
            for (int k = 0; k < n; ++k) out[std::size_t(k)] += float(y[k]) * v * in.irradiance;
        }
    }
    if (cs.fade > 0.0f)
        for (int k = 0; k < n; ++k) out[std::size_t(k)] = (1.0f - cs.fade) * out[std::size_t(k)] + cs.fade * mFallback[std::size_t(k)];
}

namespace {

// The SH basis at a unit direction, order² floats: the hard-coded polynomials up to
// kMaxFastOrder, the recurrence in double beyond.
void basisAt(int order, const glm::vec3& dir, float* y) {
    const int n = order * order;
    if (order <= sh::kMaxFastOrder) {
        sh::evalBasisFast(order, dir, std::span<float>(y, std::size_t(n)));
        return;
    }
    double yd[kMaxRuntimeCoefficients];
    sh::evalBasis(order, glm::dvec3(dir), std::span<double>(yd, std::size_t(n)));
    for (int k = 0; k < n; ++k) y[k] = float(yd[k]);
}

// The Henyey–Greenstein phase's zonal harmonics per coefficient (Funk–Hecke: band l scales by
// g^l), order² floats: what fog convolves the radiance SH with.
void phaseBands(int order, float g, float* scale) {
    float gl = 1.0f;
    for (int l = 0, k = 0; l < order; ++l, gl *= g)
        for (int m = -l; m <= l; ++m, ++k) scale[k] = gl;
}

// The Henyey–Greenstein phase function [1/sr] at the cosine μ between the light's travel and
// the scattered direction.
inline float henyeyGreensteinPhase(float mu, float g) {
    const float d = std::max(1.0f + g * g - 2.0f * g * mu, 1e-12f);
    return (1.0f - g * g) / (4.0f * float(kPi) * d * std::sqrt(d));
}

} // namespace

glm::vec3 ProbeVolume::inScattering(const glm::vec3& pos, const glm::vec3& view, float g, const SampleOptions& o) const {
    return inScatteringStrided(pos, view, g, o, nullptr, 0);
}

glm::vec3 ProbeVolume::inScattering(const glm::vec3& pos, const glm::vec3& view, float g, std::span<const float> lightTransmittance,
                                    const SampleOptions& o) const {
    const std::size_t lights = mField.runtimeLights.size();
    if (lightTransmittance.size() < lights)
        NIMBUS_THROW(InvalidArgument("ProbeVolume::inScattering: lightTransmittance: expected " + std::to_string(lights) + " values, got " +
                                     std::to_string(lightTransmittance.size())));
    return inScatteringStrided(pos, view, g, o, lightTransmittance.data(), 1);
}

glm::vec3 ProbeVolume::inScatteringStrided(const glm::vec3& pos, const glm::vec3& view, float g, const SampleOptions& o, const float* transmittance,
                                           std::size_t stride) const {
    if (!(g > -1.0f && g < 1.0f)) NIMBUS_THROW(InvalidArgument("ProbeVolume::inScattering: g: expected -1 < g < 1"));
    const float len = glm::length(view);
    if (!(len > 0.0f) || !std::isfinite(len)) NIMBUS_THROW(InvalidArgument("ProbeVolume::inScattering: viewDir: expected a finite non-zero direction"));
    const glm::vec3 v = view / len;
    const lattice::ProbeField& f = mField;
    const int n = f.coefficientCount();
    glm::vec3 sh[kMaxRuntimeCoefficients];
    SampleOptions baked = o;
    baked.layer = Layer::Baked;
    radianceSH(pos, glm::vec3(0.0f), baked, std::span<glm::vec3>(sh, std::size_t(n)));
    float y[kMaxRuntimeCoefficients];
    basisAt(f.order, v, y);
    float scale[kMaxRuntimeCoefficients];
    phaseBands(f.order, g, scale);
    glm::vec3 s(0.0f);
    for (int k = 0; k < n; ++k) s += (scale[k] * y[k]) * sh[k];
    if (o.layer == Layer::Total && !f.runtimeLights.empty()) {
        const Corners cs = corners(pos, glm::vec3(0.0f), o);
        glm::vec3 lights(0.0f);
        for (std::size_t l = 0; l < f.runtimeLights.size(); ++l) {
            const lattice::Incident in = lattice::incidentLight(f.runtimeLights[l], pos);
            const float t = transmittance ? transmittance[l * stride] : 1.0f;
            lights += t * visibilityAt(cs, l) * henyeyGreensteinPhase(glm::dot(in.towards, v), g) * in.irradiance;
        }
        s += (1.0f - cs.fade) * lights;
    }
    return s;
}

void ProbeVolume::inScatteringBatch(std::span<const float> px, std::span<const float> py, std::span<const float> pz, std::span<const float> vx,
                                    std::span<const float> vy, std::span<const float> vz, float g, std::span<float> r, std::span<float> gOut,
                                    std::span<float> b, const SampleOptions& o) const {
    fogBatch(px, py, pz, vx, vy, vz, g, r, gOut, b, o, nullptr);
}

void ProbeVolume::inScatteringBatch(std::span<const float> px, std::span<const float> py, std::span<const float> pz, std::span<const float> vx,
                                    std::span<const float> vy, std::span<const float> vz, float g, std::span<float> r, std::span<float> gOut,
                                    std::span<float> b, std::span<const float> lightTransmittance, const SampleOptions& o) const {
    const std::size_t lights = mField.runtimeLights.size(), count = px.size();
    const bool used = o.layer == Layer::Total && lights > 0;
    if (used && lightTransmittance.size() < lights * count)
        NIMBUS_THROW(InvalidArgument("ProbeVolume::inScatteringBatch: lightTransmittance: expected " + std::to_string(lights) + " x " +
                                     std::to_string(count) + " values (light-major), got " + std::to_string(lightTransmittance.size())));
    fogBatch(px, py, pz, vx, vy, vz, g, r, gOut, b, o, used ? lightTransmittance.data() : nullptr);
}

void ProbeVolume::fogBatch(std::span<const float> px, std::span<const float> py, std::span<const float> pz, std::span<const float> vx,
                           std::span<const float> vy, std::span<const float> vz, float g, std::span<float> r, std::span<float> gOut, std::span<float> b,
                           const SampleOptions& o, const float* lightTransmittance) const {
    if (!(g > -1.0f && g < 1.0f)) NIMBUS_THROW(InvalidArgument("ProbeVolume::inScatteringBatch: g: expected -1 < g < 1"));
    for (std::size_t i = 0; i < std::min({vx.size(), vy.size(), vz.size()}); ++i) {
        const float len = glm::length(glm::vec3(vx[i], vy[i], vz[i]));
        if (!(len > 0.0f) || !std::isfinite(len))
            NIMBUS_THROW(InvalidArgument("ProbeVolume::inScatteringBatch: view direction " + std::to_string(i) + ": expected a finite non-zero direction"));
    }
    float scale[kMaxRuntimeCoefficients]; // the batch kernel's band scale
    phaseBands(mField.order, g, scale);
    batch(px, py, pz, vx, vy, vz, r, gOut, b, o, false, scale, g, lightTransmittance);
}

void ProbeVolume::lightVisibility(const glm::vec3& pos, const glm::vec3& normal, const SampleOptions& o, std::span<float> out) const {
    const std::size_t lights = mField.runtimeLights.size();
    if (out.size() < lights)
        NIMBUS_THROW(InvalidArgument("ProbeVolume::lightVisibility: out: expected room for " + std::to_string(lights) + " lights, got " + std::to_string(out.size())));
    const Corners cs = corners(pos, normal, o);
    for (std::size_t l = 0; l < lights; ++l) out[l] = (1.0f - cs.fade) * visibilityAt(cs, l) + cs.fade;
}

glm::vec3 ProbeVolume::skyIrradiance(const glm::vec3& pos, const glm::vec3& normal, const SampleOptions& o) const {
    if (!mField.hasSky) return glm::vec3(0.0f);
    const int n = mField.coefficientCount();
    const Corners cs = corners(pos, normal, o);
    double y[kMaxRuntimeCoefficients];
    const float len = glm::length(normal);
    sh::evalBasis(mField.order, len > 0.0f ? glm::dvec3(normal / len) : glm::dvec3(0, 1, 0), std::span<double>(y, std::size_t(n)));
    glm::vec3 e(0.0f);
    for (int c = 0; c < cs.count; ++c) {
        const float* s = cs.field->skyOf(cs.index[c]);
        for (int k = 0; k < n; ++k) e += cs.weight[c] * mIrradianceScale[std::size_t(k)] * float(y[k]) * glm::vec3(s[3 * k], s[3 * k + 1], s[3 * k + 2]);
    }
    return (1.0f - cs.fade) * mSkyScale * e;
}

glm::vec3 ProbeVolume::runtimeDirect(const glm::vec3& pos, const glm::vec3& normal, const SampleOptions& o) const {
    const Corners cs = corners(pos, normal, o);
    const float len = glm::length(normal);
    const glm::vec3 dir = len > 0.0f ? normal / len : glm::vec3(0, 1, 0);
    glm::vec3 e(0.0f);
    for (std::size_t l = 0; l < mField.runtimeLights.size(); ++l) e += visibilityAt(cs, l) * lattice::directIrradiance(mField.runtimeLights[l], pos, dir);
    return (1.0f - cs.fade) * e;
}

glm::vec3 ProbeVolume::irradianceScalar(const glm::vec3& pos, const glm::vec3& normal, const SampleOptions& o) const {
    const int n = mField.coefficientCount();
    glm::vec3 sh[kMaxRuntimeCoefficients];
    SampleOptions baked = o;
    baked.layer = Layer::Baked;
    radianceSH(pos, normal, baked, std::span<glm::vec3>(sh, std::size_t(n)));
    float y[kMaxRuntimeCoefficients];
    const float len = glm::length(normal);
    basisAt(mField.order, len > 0.0f ? normal / len : glm::vec3(0, 1, 0), y);
    glm::vec3 e(0.0f);
    for (int k = 0; k < n; ++k) e += mIrradianceScale[std::size_t(k)] * y[k] * sh[k];
    if (o.layer == Layer::Total && !mField.runtimeLights.empty()) e += runtimeDirect(pos, normal, o);
    return e;
}

// The batch kernel is written in GCC and clang's portable vector extensions (vector_size,
// __builtin_shufflevector), which they compile to AVX-512, AVX2, SSE2 or NEON. A compiler
// without them (MSVC), or a build with NIMBUS_SCALAR_KERNEL defined (CI's check of this
// path), runs irradianceScalar point by point instead: the same results to float rounding
// (the tolerance of Runtime.BatchKernelMatchesTheScalarPathOnSyntheticFields), slower.
#if (defined(__GNUC__) || defined(__clang__)) && !defined(NIMBUS_SCALAR_KERNEL)
#define NIMBUS_VECTOR_KERNEL 1
#else
#define NIMBUS_VECTOR_KERNEL 0
#endif

#if NIMBUS_VECTOR_KERNEL
namespace {

// Note [Batch kernel]
// The batch irradiance runs 8 points per block, one point per SIMD lane (GCC vector
// extensions; compiled for AVX-512, AVX2+FMA and baseline x86-64 and chosen at load time).
// For a point p with unit normal n, trilinear weights w_c over the usable corners c of its
// lattice cell and SH coefficients L_c,k:
//     E(p, n) = Σ_k Â_l(k) Y_k(n) · Σ_c w_c L_c,k / Σ_c w_c.
// The lanes of a block that share a cell share the corners, so the corner coefficients are
// scalars broadcast to every lane and one pass over them serves all those lanes: a raster
// over a surface (coherent) needs one or two passes per block, random points up to eight.
// Lanes outside the pass's cell compute unused values and are masked, so a point's result
// never depends on which points share its block.
// With gradients each corner extrapolates from its capture point, L_c + G_c · (p − P_c)
// with P_c = lattice position + relocation offset o_c, clamped per coefficient to the range
// of the cell's usable corners (Note [Bounded gradients] in lattice/probe_field.h; the range
// is cached with the cell's corners). The constructor stores
// K_c = L_c − G_c · o_c, so that the kernel needs only p − (lattice position), which for the
// eight corners takes six lane vectors (q and q − spacing per axis).
// What a pass costs besides the FMAs is finding the corners' data; it is cached for the last
// cell (consecutive passes of a coherent batch revisit it) and found through a table of each
// brick's neighbours. Unit normals skip the square root (two Newton steps from 1).
// The kernel is instantiated for orders 2 and 3 without leak-aware weights and light layers
// (template flags), the common case, so that their code and the registers it holds go; their
// passes over cells with eight usable corners take a shorter path (Note [Plain cells]).
// Runtime lights (Layer::Total): each lane adds Σ_l (Σ_c w_c v_c,l / Σ_c w_c) · E_l(p, n),
// the corners' visibility rows broadcast like their SH and the direct term evaluated per lane
// (addRuntimeLight, the lanes' form of lattice::directIrradiance); it is added after the
// fade, scaled by (1 − t) as irradianceScalar() does.
//
// Note [Levels]
// A multi-resolution field samples each point in the finest level refined there
// (ProbeField::levelAt: one brick-table lookup per level, finest first). The batch entry takes
// chunks of 256 points: when the page table decides the level of the whole chunk at once
// (pageTableLevel: its bounding box lies in cells of one level) the kernel runs on the chunk
// as it is; otherwise it sorts the chunk by level (a stable counting sort, so a coherent batch
// stays coherent within each level), runs the kernel above on each level's points with that
// level's field and neighbour table, and scatters the results back. A point's result still
// depends only on the point: the kernel's is independent of its block, and the level of a
// point only on its position.
// Eight lanes (256 bits: one AVX register, two SSE ones) on x86-64; four (128 bits) on
// aarch64, whose NEON vectors are 128-bit and where GCC splits wider generic vectors partly
// into scalar code (docs/build.md).
#if defined(__aarch64__)
constexpr int kLanes = 4;
#else
constexpr int kLanes = 8;
#endif
using V = float __attribute__((vector_size(kLanes * sizeof(float))));
using VI = std::int32_t __attribute__((vector_size(kLanes * sizeof(std::int32_t))));

// Bit l set where lane l of a comparison mask is true (a movemask in portable vector code).
[[gnu::always_inline]] inline unsigned laneBits(const VI& m) {
#if defined(__aarch64__)
    VI t = m & VI{1, 2, 4, 8};
    t |= __builtin_shufflevector(t, t, 2, 3, 0, 1);
    t |= __builtin_shufflevector(t, t, 1, 0, 3, 2);
#else
    VI t = m & VI{1, 2, 4, 8, 16, 32, 64, 128};
    t |= __builtin_shufflevector(t, t, 4, 5, 6, 7, 0, 1, 2, 3);
    t |= __builtin_shufflevector(t, t, 2, 3, 0, 1, 6, 7, 4, 5);
    t |= __builtin_shufflevector(t, t, 1, 0, 3, 2, 5, 4, 7, 6);
#endif
    return unsigned(t[0]);
}

// lattice::distanceBin of every lane's direction `dir`, branch-free: the same major axis and
// the same comparisons against the thirds of the face (3u in double, as there, so that a
// direction on a third's edge falls in the same bin). A zero or NaN direction gets some bin
// in range (leakFactors does not use it: such a lane's weight is 1).
[[gnu::always_inline]] inline void distanceBins(const V dir[3], VI& out) {
    static_assert(lattice::kDistanceBinsPerEdge == 3, "the thirds of a face");
    using VD = double __attribute__((vector_size(kLanes * sizeof(double))));
    const V x = dir[0], y = dir[1], z = dir[2];
    const V ax = x < 0.0f ? -x : x, ay = y < 0.0f ? -y : y, az = z < 0.0f ? -z : z;
    const VI xMajor = (ax >= ay) & (ax >= az), yMajor = ~xMajor & (ay >= az); // else z
    const V u = xMajor ? (x >= 0.0f ? z : -z) : yMajor ? x : (z >= 0.0f ? -x : x);
    const V v = yMajor ? (y >= 0.0f ? z : -z) : y;
    const V m = xMajor ? ax : yMajor ? ay : az;
    const VI face = xMajor ? (x >= 0.0f ? VI{} : VI{} + 1) : yMajor ? (y >= 0.0f ? VI{} + 2 : VI{} + 3) : (z >= 0.0f ? VI{} + 4 : VI{} + 5);
    const VD u3 = 3.0 * __builtin_convertvector(u, VD), v3 = 3.0 * __builtin_convertvector(v, VD), md = __builtin_convertvector(m, VD);
    // A true comparison is −1 per lane: the counts are negated sums.
    const VI col = -(__builtin_convertvector(u3 >= -md, VI) + __builtin_convertvector(u3 >= md, VI));
    const VI row = -(__builtin_convertvector(v3 <= md, VI) + __builtin_convertvector(v3 <= -md, VI));
    out = (face * 3 + row) * 3 + col;
}

// The unit normals leakFactors() weighs with: `normal` / |normal| per lane (as leakFactor()
// divides), and which lanes have a normal at all.
struct LeakNormals {
    V unit[3];
    VI has;
};
[[gnu::always_inline]] inline void leakNormals(const V normal[3], LeakNormals& out) {
    const V n2 = normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2];
    V nlen;
    for (int l = 0; l < kLanes; ++l) nlen[l] = std::sqrt(n2[l]); // (vectorised: square roots without errno)
    out.has = nlen > 0.0f;
    const V safeLen = out.has ? nlen : (V{} + 1.0f);
    for (int a = 0; a < 3; ++a) out.unit[a] = normal[a] / safeLen;
}

// leakFactor() for every lane at once, with its operations per lane but for 1/dist, which
// multiplies: offsets `d` from probe slot `i` to the points, their normals `n`, into `out`, and
// the visibility factor alone into `visible` (out-parameters: a vector returned by value would
// change the ABI between the clones).
[[gnu::always_inline]] inline void leakFactors(const lattice::ProbeField& f, std::size_t i, const V d[3], const LeakNormals& n, V& out, V& visible) {
    const V d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    V dist;
    for (int l = 0; l < kLanes; ++l) dist[l] = std::sqrt(d2[l]);
    const VI far = dist > kCoincident * float(f.layout.spacing); // not: the probe is at the point (weight 1)
    const V inv = 1.0f / (far ? dist : (V{} + 1.0f));
    const V dir[3] = {d[0] * inv, d[1] * inv, d[2] * inv};
    const V cosine = -dir[0] * n.unit[0] + -dir[1] * n.unit[1] + -dir[2] * n.unit[2];
    const V wrap = 0.5f * (cosine + 1.0f);
    V w = n.has ? wrap * wrap + kWrapBias : (V{} + 1.0f);
    VI bin;
    distanceBins(dir, bin);
    V mean, mean2;
    const float* stats = f.distances.data() + i * lattice::kDistanceBins * 2;
    for (int l = 0; l < kLanes; ++l) {
        mean[l] = stats[std::size_t(bin[l]) * 2];
        mean2[l] = stats[std::size_t(bin[l]) * 2 + 1];
    }
    const double spacing = f.layout.spacing;
    const V floorVar = V{} + kVarianceFloor * float(spacing * spacing);
    V var = mean2 - mean * mean;
    var = var < floorVar ? floorVar : var; // std::max(var, floor)
    const V gap = dist - mean;
    const V cheb = var / (var + gap * gap);
    static_assert(lattice::kLeakChebyshevPower == 3, "the power as lattice::leakChebyshevPower multiplies it out");
    V power = cheb * cheb * cheb;
    power = power < kChebyshevFloor ? (V{} + kChebyshevFloor) : power;
    w = dist > mean ? w * power : w;
    out = far ? w : (V{} + 1.0f);
    visible = far && dist > mean ? power : (V{} + 1.0f);
}

struct KernelInput {
    const lattice::ProbeField* field;
    const float* shAtLattice; // K_c table, or null without gradients
    const float* scale;       // Â per coefficient
    const float* zeros;       // 64 × 9 zeros: the row of an unusable corner
    const std::int32_t* brickNeighbours;
    const glm::vec3* fallback;
    SampleOptions options;
    bool gradients;
    bool leak;
    // Light layers (Layer::Total with runtime lights), else lightCount 0.
    const lattice::RuntimeLight* lights;
    int lightCount;
    // Note [Shadow edges]: the field's shadow-edge distances, and the ramp across an edge [m].
    bool edges = false;
    float edgeRamp = 1.0f;
    bool general = false; // the general path alone (ProbeVolume::irradianceBatchGeneral)
    // Fog (ProbeVolume::inScatteringBatch): the "normals" are view directions, `scale` the
    // phase's zonal harmonics g^l, no normal term in the leak-aware weights, and the runtime
    // lights weighted by the phase instead of the cosine.
    bool fog = false;
    float fogG = 0.0f;
};

// Each runtime light's direct irradiance at the block's points times its visibility (one
// value per lane), added to er/eg/eb: lattice::incidentLight and directIrradiance in lanes.
// With `fog`, nrm are the view directions and the light is weighted by the phase
// p_HG(ω_l · v; g) instead of the cosine (ProbeVolume::inScattering).
[[gnu::always_inline]] inline void addRuntimeLight(const lattice::RuntimeLight& L, const V& vis, const V p[3], const V nrm[3], bool fog, float g,
                                                   V& er, V& eg, V& eb) {
    if (lattice::isAreaLight(L.type)) { // the closed forms, lane by lane
        for (int l = 0; l < kLanes; ++l) {
            const glm::vec3 at(p[0][l], p[1][l], p[2][l]), n(nrm[0][l], nrm[1][l], nrm[2][l]);
            glm::vec3 e;
            if (fog) {
                const lattice::Incident in = lattice::incidentLight(L, at);
                e = vis[l] * henyeyGreensteinPhase(glm::dot(in.towards, n), g) * in.irradiance;
            } else {
                e = vis[l] * lattice::directIrradiance(L, at, n);
            }
            er[l] += e.x;
            eg[l] += e.y;
            eb[l] += e.z;
        }
        return;
    }
    V tx, ty, tz, scale;
    if (L.type == lattice::RuntimeLightType::Directional) {
        tx = V{} - L.direction.x;
        ty = V{} - L.direction.y;
        tz = V{} - L.direction.z;
        scale = V{} + 1.0f;
    } else {
        const V lx = L.position.x - p[0], ly = L.position.y - p[1], lz = L.position.z - p[2];
        const V len2 = lx * lx + ly * ly + lz * lz;
        V len;
        for (int l = 0; l < kLanes; ++l) len[l] = std::sqrt(len2[l]);
        const VI usable = (len > 0.0f) & (len <= std::numeric_limits<float>::max());
        V dist = len > lattice::kRuntimeLightMinDistance ? len : (V{} + lattice::kRuntimeLightMinDistance);
        dist = usable ? dist : (V{} + lattice::kRuntimeLightMinDistance);
        const V inv = 1.0f / (usable ? len : (V{} + 1.0f));
        tx = usable ? lx * inv : V{};
        ty = usable ? ly * inv : (V{} - 1.0f);
        tz = usable ? lz * inv : V{};
        scale = 1.0f / (dist * dist);
        if (L.type == lattice::RuntimeLightType::Spot) {
            const V c = -(tx * L.direction.x + ty * L.direction.y + tz * L.direction.z);
            const float span = L.cosInner - L.cosOuter;
            const V x = (c - L.cosOuter) * (1.0f / (span > 0.0f ? span : 1.0f));
            const V smooth = x * x * (3.0f - 2.0f * x);
            scale = c <= L.cosOuter ? V{} : (c < L.cosInner ? scale * smooth : scale);
        }
    }
    V cosv = nrm[0] * tx + nrm[1] * ty + nrm[2] * tz;
    if (fog) { // henyeyGreensteinPhase in lanes
        V d = 1.0f + g * g - 2.0f * g * cosv;
        d = d > 1e-12f ? d : (V{} + 1e-12f);
        V root;
        for (int l = 0; l < kLanes; ++l) root[l] = std::sqrt(d[l]);
        cosv = (1.0f - g * g) / (4.0f * float(kPi) * d * root);
    } else {
        cosv = cosv > 0.0f ? cosv : V{};
    }
    const V f = vis * scale * cosv;
    er += f * L.intensity.x;
    eg += f * L.intensity.y;
    eb += f * L.intensity.z;
}

// The cosine-convolved basis Â_l Y_k(n) of orders 2 (N = 4) and 3 (N = 9):
// sh::basisPolynomials' constants times Â₀ = π, Â₁ = 2π/3, Â₂ = π/4 (one rounding where the
// general path has two: within the kernels' agreement with irradianceScalar).
template <int N>
[[gnu::always_inline]] inline void convolvedBasis(const V& x, const V& y, const V& z, V* out) {
    out[0] = V{} + 0.886226925452757f;
    out[1] = -1.023326707946489f * y;
    out[2] = 1.023326707946489f * z;
    out[3] = -1.023326707946489f * x;
    if constexpr (N == 9) {
        out[4] = 0.858085530809783f * x * y;
        out[5] = -0.858085530809783f * y * z;
        out[6] = 0.247707956100376f * (3.0f * z * z - 1.0f);
        out[7] = -0.858085530809783f * x * z;
        out[8] = 0.429042765404892f * (x * x - y * y);
    }
}

struct Points {
    const float* in[6]; // px, py, pz, nx, ny, nz
    float* out[3];      // r, g, b
    std::size_t count;
    // Fog's volumetric shadow: light l's term at point i times lightT[l · lightStride + i].
    const float* lightT = nullptr;
    std::size_t lightStride = 0;
};

// N: the coefficient count when known at compile time (4, 9), else 0 (read from the field).
// Leak, Lights, Gradients: false compiles that feature out (the common cases' instantiations:
// dead code and the registers it holds go); true reads it from `in`.
template <int N, bool Leak, bool Lights, bool Gradients>
[[gnu::always_inline]] inline void runBlocks(const KernelInput& in, const Points& pts) {
    const bool leak = Leak && in.leak;
    const int lightCount = Lights ? in.lightCount : 0;
    const bool gradients = Gradients && in.gradients;
    const lattice::ProbeField& f = *in.field;
    const lattice::LatticeLayout& L = f.layout;
    const int n = N > 0 ? N : f.coefficientCount();
    const int order = N == 4 ? 2 : N == 9 ? 3 : f.order;
    const float h = float(L.spacing), invH = float(1.0 / L.spacing);
    const glm::vec3 origin(L.origin);
    const std::uint8_t usableFlags = leak ? std::uint8_t(lattice::kProbeValid) : std::uint8_t(lattice::kProbeValid | lattice::kProbeFilled);
    const bool fade = in.options.outside == Outside::Fade;
    const glm::ivec3 brickDims = L.brickDims();
    const std::int32_t* brickTable = f.brickTable.data();
    const std::uint8_t* flags = f.flags.data();
    const float* shBase = gradients ? in.shAtLattice : f.sh.data();
    const float* gradBase = gradients ? f.gradients.data() : nullptr;
    VI maxBase[3];
    V maxCoord[3];
    bool flat[3];
    for (int a = 0; a < 3; ++a) {
        maxBase[a] = VI{} + std::max(0, L.dims[a] - 2);
        maxCoord[a] = V{} + float(L.dims[a] - 1);
        flat[a] = L.dims[a] == 1;
    }

    struct CellCorners {
        glm::ivec3 cell{-1};
        std::size_t index[8];
        const float* corner[8];
        const float* grad[8];
        const float* vis[8]; // the corner's visibility row (runtime lights), or zeros
        const float* edge[8]; // its shadow-edge distances, or zeros
        float usable[8];
        bool any = false;
        bool all = false; // every corner usable
        // With gradients: each coefficient's range over the usable corners (Note [Bounded gradients]).
        float lo[3 * kMaxRuntimeCoefficients], hi[3 * kMaxRuntimeCoefficients];
    } cache;
    for (std::size_t i0 = 0; i0 < pts.count; i0 += kLanes) {
        const std::size_t m = std::min<std::size_t>(kLanes, pts.count - i0);
        V v[6];
        if (m == kLanes) {
            for (int a = 0; a < 6; ++a) std::memcpy(&v[a], pts.in[a] + i0, sizeof(V));
        } else { // the tail: pad with the last point (its lanes join that point's pass)
            for (int a = 0; a < 6; ++a) {
                float lanes[kLanes];
                for (int l = 0; l < kLanes; ++l) lanes[l] = pts.in[a][i0 + std::min<std::size_t>(std::size_t(l), m - 1)];
                std::memcpy(&v[a], lanes, sizeof(V));
            }
        }
        const V px = v[0], py = v[1], pz = v[2];

        // Unit normal (a zero normal means +Y) and the cosine-convolved basis Â_l Y_k(n).
        const V len2 = v[3] * v[3] + v[4] * v[4] + v[5] * v[5];
        // 1/|n|: engines pass unit normals, so near 1 two Newton steps from 1 give it to float
        // precision (relative error < 1e-8 for |len² − 1| < 0.01) without the square root and
        // division; other lanes take the exact path. Each lane's choice depends on its own
        // normal only.
        const V eps = len2 - 1.0f;
        const VI nearUnit = (eps < 0.01f) & (eps > -0.01f);
        V invLen = 1.5f - 0.5f * len2;
        invLen = invLen * (1.5f - 0.5f * len2 * invLen * invLen);
        const VI zeroNormal = len2 <= 0.0f;
        if (laneBits(nearUnit) != (1u << kLanes) - 1) {
            V len;
            for (int l = 0; l < kLanes; ++l) len[l] = std::sqrt(len2[l]);
            invLen = nearUnit ? invLen : 1.0f / (zeroNormal ? (V{} + 1.0f) : len);
        }
        const V dx = zeroNormal ? V{} : v[3] * invLen;
        const V dy = zeroNormal ? (V{} + 1.0f) : v[4] * invLen;
        const V dz = zeroNormal ? V{} : v[5] * invLen;
        V y[N > 0 ? N : kMaxRuntimeCoefficients];
        if constexpr (N == 0) std::fill(std::begin(y), std::end(y), V{});
        if constexpr (N == 4 || N == 9) { // Â_l Y_k(n), the constants premultiplied
            if (in.fog) { // the phase's zonal harmonics instead
                sh::basisPolynomials(order, dx, dy, dz, y);
                for (int k = 0; k < n; ++k) y[k] *= in.scale[k];
            } else {
                convolvedBasis<N>(dx, dy, dz, y);
            }
        } else if (order <= sh::kMaxFastOrder) {
            sh::basisPolynomials(order, dx, dy, dz, y);
        } else {
            double yd[kMaxRuntimeCoefficients];
            for (int l = 0; l < kLanes; ++l) {
                sh::evalBasis(order, glm::dvec3(dx[l], dy[l], dz[l]), std::span<double>(yd, std::size_t(n)));
                for (int k = 0; k < n; ++k) y[k][l] = float(yd[k]);
            }
        }
        if constexpr (N != 4 && N != 9)
            for (int k = 0; k < n; ++k) y[k] *= in.scale[k];

        // Lattice cell, fractions and distance outside the lattice.
        const V p[3] = {px, py, pz};
        V frac[3], q[3], outside{};
        VI base[3];
        for (int a = 0; a < 3; ++a) {
            const V raw = (p[a] - origin[a]) * invH;
            V g = raw > 0.0f ? raw : V{}; // NaN → 0
            g = g < maxCoord[a] ? g : maxCoord[a];
            if (fade) {
                const V d = (raw - g) * h;
                const V ad = d < 0.0f ? -d : d;
                outside = ad > outside ? ad : outside;
            }
            const VI b = __builtin_convertvector(g, VI);
            base[a] = b < maxBase[a] ? b : maxBase[a];
            frac[a] = flat[a] ? V{} : g - __builtin_convertvector(base[a], V);
            q[a] = frac[a] * h; // clamped position − cell corner [m]
        }

        V outR{}, outG{}, outB{};
        V dirR{}, dirG{}, dirB{}; // the runtime lights' direct light (added after the fade)
        const V unitNormal[3] = {dx, dy, dz};
        unsigned remaining = (1u << kLanes) - 1;
        while (remaining) {
            const int lead = __builtin_ctz(remaining);
            const glm::ivec3 cell(base[0][lead], base[1][lead], base[2][lead]);
            const VI inCell = (base[0] == cell.x) & (base[1] == cell.y) & (base[2] == cell.z);
            const unsigned inCellBits = laneBits(inCell);
            remaining &= ~inCellBits;

            // The usable corners of this cell and their weights per lane.
            const glm::vec3 cellPos = origin + h * glm::vec3(cell);
            // All eight corners, always: an unusable one reads a zero row with zero weight,
            // so the loops below have fixed trip counts and no branches.
            // The corners' data, cached: consecutive passes of a coherent batch share cells.
            if (cell != cache.cell) {
                cache.cell = cell;
                std::int64_t idx[8]; // data indices (−1: unallocated)
                const glm::ivec3 lc = cell & 3, cb0 = cell >> 2;
                const std::int32_t slot0 = brickTable[lattice::LatticeLayout::brickIndex(cb0, brickDims)];
                if (slot0 >= 0) { // the cell's brick, then its neighbours' slots
                    const std::int32_t* nb = in.brickNeighbours + std::size_t(slot0) * 8;
                    for (int c = 0; c < 8; ++c) {
                        const glm::ivec3 pc = lc + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1); // 0…4 per axis
                        const std::int32_t slot = nb[(pc.x >> 2) + 2 * (pc.y >> 2) + 4 * (pc.z >> 2)];
                        const glm::ivec3 l = pc & 3;
                        idx[c] = slot < 0 ? -1 : std::int64_t(slot) * lattice::kProbesPerBrick + l.x + 4 * (l.y + 4 * l.z);
                    }
                } else { // the cell's own brick is not allocated; its neighbours may be
                    for (int c = 0; c < 8; ++c) {
                        const glm::ivec3 pc = cell + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
                        idx[c] = -1;
                        if (pc.x < L.dims.x && pc.y < L.dims.y && pc.z < L.dims.z) { // cell ≥ 0 by construction
                            const glm::ivec3 b = pc >> 2, l = pc & 3;
                            const std::int32_t slot = brickTable[lattice::LatticeLayout::brickIndex(b, brickDims)];
                            if (slot >= 0) idx[c] = std::int64_t(slot) * lattice::kProbesPerBrick + l.x + 4 * (l.y + 4 * l.z);
                        }
                    }
                }
                // A corner past the lattice's far face (a lattice one probe thick there) may be
                // a padding slot of an allocated brick: the dims test keeps it out.
                cache.any = false;
                cache.all = true;
                for (int c = 0; c < 8; ++c) {
                    const bool inside = cell.x + (c & 1) < L.dims.x && cell.y + ((c >> 1) & 1) < L.dims.y && cell.z + (c >> 2) < L.dims.z;
                    const bool usable = inside && idx[c] >= 0 && (flags[std::size_t(idx[c])] & usableFlags);
                    const std::size_t i = usable ? std::size_t(idx[c]) : 0;
                    cache.index[c] = i;
                    cache.corner[c] = usable ? shBase + i * std::size_t(n) * 3 : in.zeros;
                    cache.grad[c] = usable && gradients ? gradBase + i * std::size_t(n) * 9 : in.zeros;
                    cache.vis[c] = usable && lightCount > 0 ? f.visibilityOf(i) : in.zeros;
                    cache.edge[c] = usable && lightCount > 0 && in.edges ? f.edgeDistanceOf(i) : in.zeros;
                    cache.usable[c] = usable ? 1.0f : 0.0f;
                    cache.any |= usable;
                    cache.all &= usable;
                }
                if (gradients && cache.any) {
                    // The corners' own SH L_c: their K_c row (already in cache) unless relocated,
                    // as the constructor shifted only those.
                    // In lane vectors: whole chunks of 8 coefficients, then the rest one by one.
                    const int rowLength = 3 * n, chunks = rowLength / kLanes;
                    V lo[3 * kMaxRuntimeCoefficients / kLanes]{}, hi[3 * kMaxRuntimeCoefficients / kLanes]{};
                    bool first = true;
                    for (int c = 0; c < 8; ++c) {
                        if (cache.usable[c] == 0.0f) continue;
                        const float* o = &f.offsets[3 * cache.index[c]];
                        const float* s = o[0] == 0.0f && o[1] == 0.0f && o[2] == 0.0f ? cache.corner[c] : f.shOf(cache.index[c]);
                        for (int chunk = 0; chunk < chunks; ++chunk) {
                            V x;
                            std::memcpy(&x, s + chunk * kLanes, sizeof(V));
                            if (first) {
                                lo[chunk] = hi[chunk] = x;
                            } else {
                                lo[chunk] = x < lo[chunk] ? x : lo[chunk];
                                hi[chunk] = x > hi[chunk] ? x : hi[chunk];
                            }
                        }
                        for (int j = chunks * kLanes; j < rowLength; ++j) {
                            cache.lo[j] = first ? s[j] : std::min(cache.lo[j], s[j]);
                            cache.hi[j] = first ? s[j] : std::max(cache.hi[j], s[j]);
                        }
                        first = false;
                    }
                    std::memcpy(cache.lo, lo, sizeof(V) * std::size_t(chunks));
                    std::memcpy(cache.hi, hi, sizeof(V) * std::size_t(chunks));
                }
            }
            const float* const* corner = cache.corner;
            const float* const* grad = cache.grad;
            const float* usableF = cache.usable;
            const bool anyUsable = cache.any;

            // Trilinear weights per lane (times the leak-aware factors).
            V w[8];
            V wsum{};
            float leakF[8][kLanes];
            // The runtime lights' weights: without the normal term (Note [Light weights]).
            const bool lightWeights = leak && lightCount > 0;
            V wl[8];
            V lsum{};
            float visF[8][kLanes];
            const V wx[2] = {1.0f - frac[0], frac[0]}, wy[2] = {1.0f - frac[1], frac[1]}, wz[2] = {1.0f - frac[2], frac[2]};
            const V wxy[4] = {wx[0] * wy[0], wx[1] * wy[0], wx[0] * wy[1], wx[1] * wy[1]};
            // Note [Plain cells]: without leak-aware weights, light layers or gradients, in a cell
            // whose eight corners are all usable, the trilinear weights sum to 1 (to a rounding),
            // so nothing is normalised: each corner's irradiance at the lanes' normals
            // (Σ_k Â Y_k L_c,k, a chain per corner and channel: 24 independent chains), then
            // their weighted sum.
            if (!leak && lightCount == 0 && !gradients && cache.all && !in.general) {
                V accR{}, accG{}, accB{};
#pragma GCC unroll 8
                for (int c = 0; c < 8; ++c) {
                    const float* s = corner[c];
                    V er = y[0] * s[0], eg = y[0] * s[1], eb = y[0] * s[2];
#pragma GCC unroll 16
                    for (int k = 1; k < n; ++k) {
                        er += y[k] * s[3 * k];
                        eg += y[k] * s[3 * k + 1];
                        eb += y[k] * s[3 * k + 2];
                    }
                    const V wc = wxy[c & 3] * wz[c >> 2];
                    accR += wc * er;
                    accG += wc * eg;
                    accB += wc * eb;
                }
                outR = inCell ? accR : outR;
                outG = inCell ? accG : outG;
                outB = inCell ? accB : outB;
                continue;
            }
            // Set when leak, read only then; GCC at -O1 (the TSan build) cannot see that.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
            LeakNormals leakN{};
            if (leak && !in.fog) leakNormals(v + 3, leakN); // fog: no normal term
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
            for (int c = 0; c < 8; ++c) {
                V tri = wxy[c & 3] * wz[c >> 2] * usableF[c];
                wl[c] = V{};
                if (leak && usableF[c] > 0.0f) {
                    const std::size_t i = cache.index[c];
                    const glm::vec3 cb(float(c & 1), float((c >> 1) & 1), float(c >> 2));
                    const glm::vec3 probePos = cellPos + h * cb + glm::vec3(f.offsets[3 * i], f.offsets[3 * i + 1], f.offsets[3 * i + 2]);
                    const V d[3] = {(cellPos.x + q[0]) - probePos.x, (cellPos.y + q[1]) - probePos.y, (cellPos.z + q[2]) - probePos.z};
                    V lf, vf;
                    leakFactors(f, i, d, leakN, lf, vf);
                    lf = inCell ? lf : (V{} + 1.0f);
                    for (int l = 0; l < kLanes; ++l) leakF[c][l] = lf[l];
                    if (lightWeights) {
                        vf = inCell ? vf : (V{} + 1.0f);
                        for (int l = 0; l < kLanes; ++l) visF[c][l] = vf[l];
                        const V vw = tri * vf;
                        wl[c] = tri > 0.0f ? (vw > kWeightFloor ? vw : (V{} + kWeightFloor)) : V{};
                        lsum += wl[c];
                    }
                    const V lw = tri * lf;
                    tri = tri > 0.0f ? (lw > kWeightFloor ? lw : (V{} + kWeightFloor)) : V{};
                }
                w[c] = tri;
                wsum += tri;
            }
            if (!anyUsable) { // no usable probe: zero lighting (then the fade, if any)
                outR = inCell ? V{} : outR;
                outG = inCell ? V{} : outG;
                outB = inCell ? V{} : outB;
                continue;
            }
            // Every usable corner has zero trilinear weight (the point lies on the far face
            // of the cell from them): weight them equally, as radianceSH() does.
            const VI none = wsum <= 0.0f;
            if (laneBits(none) & inCellBits) {
                wsum = V{};
                lsum = V{};
                for (int c = 0; c < 8; ++c) {
                    V alt = V{} + usableF[c], altL = alt;
                    if (leak && usableF[c] > 0.0f)
                        for (int l = 0; l < kLanes; ++l) alt[l] = std::max(leakF[c][l], kWeightFloor);
                    if (lightWeights && usableF[c] > 0.0f)
                        for (int l = 0; l < kLanes; ++l) altL[l] = std::max(visF[c][l], kWeightFloor);
                    w[c] = none ? alt : w[c];
                    wsum += w[c];
                    wl[c] = none ? altL : wl[c];
                    lsum += wl[c];
                }
            }
            const V invSum = 1.0f / (wsum > 0.0f ? wsum : (V{} + 1.0f));

            // Sums over the corners in two chains of four (FMA latency bounds one chain of
            // eight; a full tree costs more additions).
            V accR{}, accG{}, accB{};
            if (!gradients) {
#pragma GCC unroll 16
                for (int k = 0; k < n; ++k) {
                    V t[3];
                    for (int ch = 0; ch < 3; ++ch) {
                        V half[2];
                        for (int hh = 0; hh < 2; ++hh) {
                            const int c = 4 * hh;
                            half[hh] = w[c] * corner[c][3 * k + ch];
                            half[hh] += w[c + 1] * corner[c + 1][3 * k + ch];
                            half[hh] += w[c + 2] * corner[c + 2][3 * k + ch];
                            half[hh] += w[c + 3] * corner[c + 3][3 * k + ch];
                        }
                        t[ch] = half[0] + half[1];
                    }
                    accR += y[k] * t[0];
                    accG += y[k] * t[1];
                    accB += y[k] * t[2];
                }
            } else {
                V qa[3][2];
                for (int a = 0; a < 3; ++a) {
                    qa[a][0] = q[a];
                    qa[a][1] = q[a] - h;
                }
                for (int k = 0; k < n; ++k) {
                    V t[3];
                    for (int ch = 0; ch < 3; ++ch) {
                        const V lo = V{} + cache.lo[3 * k + ch], hi = V{} + cache.hi[3 * k + ch];
                        V term[8];
                        for (int c = 0; c < 8; ++c) {
                            const float* g = grad[c] + 9 * k + 3 * ch;
                            V x = corner[c][3 * k + ch] + g[0] * qa[0][c & 1] + g[1] * qa[1][(c >> 1) & 1] + g[2] * qa[2][(c >> 2) & 1];
                            x = x < lo ? lo : x; // Note [Bounded gradients]: within the cell's range
                            x = x > hi ? hi : x;
                            term[c] = w[c] * x;
                        }
                        t[ch] = ((term[0] + term[1]) + (term[2] + term[3])) + ((term[4] + term[5]) + (term[6] + term[7]));
                    }
                    accR += y[k] * t[0];
                    accG += y[k] * t[1];
                    accB += y[k] * t[2];
                }
            }
            outR = inCell ? accR * invSum : outR;
            outG = inCell ? accG * invSum : outG;
            outB = inCell ? accB * invSum : outB;
            if (lightCount > 0) {
                V er{}, eg{}, eb{};
                const V* lw = lightWeights ? wl : w;
                const V invLSum = lightWeights ? 1.0f / (lsum > 0.0f ? lsum : (V{} + 1.0f)) : invSum;
                for (int l = 0; l < lightCount; ++l) {
                    V vis{};
                    if (in.edges && lattice::hasShadowEdge(in.lights[l].type)) { // lattice::edgeVisibility in lanes
                        V d{};
                        for (int c = 0; c < 8; ++c) d += lw[c] * cache.edge[c][l];
                        vis = 0.5f + (d * invLSum) * (1.0f / in.edgeRamp);
                        vis = vis < 0.0f ? V{} : vis;
                        vis = vis > 1.0f ? (V{} + 1.0f) : vis;
                    } else {
                        for (int c = 0; c < 8; ++c) vis += lw[c] * cache.vis[c][l];
                        vis *= invLSum;
                    }
                    if (pts.lightT) { // the tail's lanes repeat the last point, as its inputs do
                        const float* t = pts.lightT + std::size_t(l) * pts.lightStride + i0;
                        V tl;
                        for (int k = 0; k < kLanes; ++k) tl[k] = t[std::min<std::size_t>(std::size_t(k), m - 1)];
                        vis *= tl;
                    }
                    addRuntimeLight(in.lights[l], vis, p, unitNormal, in.fog, in.fogG, er, eg, eb);
                }
                dirR = inCell ? er : dirR;
                dirG = inCell ? eg : dirG;
                dirB = inCell ? eb : dirB;
            }
        }

        if (fade) {
            if (laneBits(outside > 0.0f)) {
                const float fd = in.options.fadeDistance;
                V t = fd > 0.0f ? outside * (1.0f / fd) : (outside > 0.0f ? (V{} + 1.0f) : V{});
                t = t < 1.0f ? t : (V{} + 1.0f);
                V fr{}, fg{}, fb{};
                for (int k = 0; k < n; ++k) {
                    fr += y[k] * in.fallback[k].x;
                    fg += y[k] * in.fallback[k].y;
                    fb += y[k] * in.fallback[k].z;
                }
                outR = (1.0f - t) * outR + t * fr;
                outG = (1.0f - t) * outG + t * fg;
                outB = (1.0f - t) * outB + t * fb;
                dirR *= 1.0f - t;
                dirG *= 1.0f - t;
                dirB *= 1.0f - t;
            }
        }
        outR += dirR;
        outG += dirG;
        outB += dirB;
        if (m == kLanes) {
            std::memcpy(pts.out[0] + i0, &outR, sizeof(V));
            std::memcpy(pts.out[1] + i0, &outG, sizeof(V));
            std::memcpy(pts.out[2] + i0, &outB, sizeof(V));
        } else {
            for (std::size_t l = 0; l < m; ++l) {
                pts.out[0][i0 + l] = outR[l];
                pts.out[1][i0 + l] = outG[l];
                pts.out[2][i0 + l] = outB[l];
            }
        }
    }
}

// On x86-64 the kernel is compiled for AVX-512 and AVX2 beside the baseline, and the loader
// picks the machine's best (nimbus/core/cpu_dispatch.h).
NIMBUS_CPU_CLONES
void irradianceKernel(const KernelInput& in, const Points& pts) {
    // The common cases (no leak-aware weights, no light layers) without their code.
    const bool plain = !in.leak && in.lightCount == 0 && !in.general;
    switch (in.field->coefficientCount()) {
    case 4:
        if (plain && !in.gradients) runBlocks<4, false, false, false>(in, pts);
        else if (plain) runBlocks<4, false, false, true>(in, pts);
        else runBlocks<4, true, true, true>(in, pts);
        break;
    case 9:
        if (plain && !in.gradients) runBlocks<9, false, false, false>(in, pts);
        else if (plain) runBlocks<9, false, false, true>(in, pts);
        else runBlocks<9, true, true, true>(in, pts);
        break;
    default: runBlocks<0, true, true, true>(in, pts); break;
    }
}

} // namespace

namespace {

// ProbeVolume::levelAt's page-table step for n points, branch-free so that it vectorises: each
// point's level from `cellLevel`, or `open` where the table does not decide it or the point is
// outside the level-0 cells.
void pageTableLevels(const glm::ivec3& dims, const glm::vec3& origin, float invH, const std::uint8_t* cellLevel, std::uint8_t open,
                     const float* px, const float* py, const float* pz, std::size_t n, std::uint8_t* out) {
    const float cx = float(dims.x - 1), cy = float(dims.y - 1), cz = float(dims.z - 1);
    const std::uint32_t sx = std::uint32_t(dims.x - 1), sxy = sx * std::uint32_t(dims.y - 1); // ≤ kMaxPageTable cells
    for (std::size_t i = 0; i < n; ++i) {
        const float gx = (px[i] - origin.x) * invH, gy = (py[i] - origin.y) * invH, gz = (pz[i] - origin.z) * invH;
        const bool inside = (gx >= 0.0f) & (gx < cx) & (gy >= 0.0f) & (gy < cy) & (gz >= 0.0f) & (gz < cz); // no branches
        // Converted only once inside (a NaN or huge float does not convert to an int).
        const std::uint32_t cell = std::uint32_t(inside ? gx : 0.0f) + sx * std::uint32_t(inside ? gy : 0.0f) + sxy * std::uint32_t(inside ? gz : 0.0f);
        out[i] = inside ? cellLevel[cell] : open;
    }
}

// The level every one of n points samples when the page table decides it for all of them at
// once, else `open`: the points' bounding box (g = (p − origin)·invH is monotonic in p, so the
// box's cells hold every point's cell) covers at most kMaxBoxCells cells, all of one level.
// NaN coordinates leave it open (levelAt decides those).
std::uint8_t pageTableLevel(const glm::ivec3& dims, const glm::vec3& origin, float invH, const std::uint8_t* cellLevel, std::uint8_t open,
                            const float* const p[3], std::size_t n) {
    constexpr int kMaxBoxCells = 64;
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        // Eight lanes of minima and maxima, so that the loop vectorises (a NaN is caught by
        // `finite`, whatever it does to the lanes).
        float mnl[kLanes], mxl[kLanes];
        int finite = 1;
        std::fill(mnl, mnl + kLanes, p[a][0]);
        std::fill(mxl, mxl + kLanes, p[a][0]);
        std::size_t i = 0;
        for (; i + std::size_t(kLanes) <= n; i += std::size_t(kLanes))
            for (int j = 0; j < kLanes; ++j) {
                const float v = p[a][i + j];
                mnl[j] = v < mnl[j] ? v : mnl[j];
                mxl[j] = v > mxl[j] ? v : mxl[j];
                finite &= int(v == v);
            }
        for (; i < n; ++i) {
            const float v = p[a][i];
            mnl[0] = v < mnl[0] ? v : mnl[0];
            mxl[0] = v > mxl[0] ? v : mxl[0];
            finite &= int(v == v);
        }
        const float mn = *std::min_element(mnl, mnl + kLanes), mx = *std::max_element(mxl, mxl + kLanes);
        const float gmin = (mn - origin[a]) * invH, gmax = (mx - origin[a]) * invH;
        if (!finite || !(gmin >= 0.0f) || !(gmax < float(dims[a] - 1))) return open;
        lo[a] = int(gmin);
        hi[a] = int(gmax);
    }
    if ((hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1) > kMaxBoxCells) return open;
    const std::size_t sx = std::size_t(dims.x - 1), sxy = sx * std::size_t(dims.y - 1);
    const std::uint8_t level = cellLevel[std::size_t(lo[0]) + sx * std::size_t(lo[1]) + sxy * std::size_t(lo[2])];
    for (int z = lo[2]; z <= hi[2]; ++z)
        for (int y = lo[1]; y <= hi[1]; ++y)
            for (int x = lo[0]; x <= hi[0]; ++x)
                if (cellLevel[std::size_t(x) + sx * std::size_t(y) + sxy * std::size_t(z)] != level) return open;
    return level;
}

} // namespace
#endif // NIMBUS_VECTOR_KERNEL

void ProbeVolume::irradianceBatch(std::span<const float> px, std::span<const float> py, std::span<const float> pz,
                                  std::span<const float> nx, std::span<const float> ny, std::span<const float> nz,
                                  std::span<float> r, std::span<float> g, std::span<float> b, const SampleOptions& o) const {
    batch(px, py, pz, nx, ny, nz, r, g, b, o, false);
}

void ProbeVolume::irradianceBatchGeneral(std::span<const float> px, std::span<const float> py, std::span<const float> pz,
                                         std::span<const float> nx, std::span<const float> ny, std::span<const float> nz,
                                         std::span<float> r, std::span<float> g, std::span<float> b, const SampleOptions& o) const {
    batch(px, py, pz, nx, ny, nz, r, g, b, o, true);
}

void ProbeVolume::batch(std::span<const float> px, std::span<const float> py, std::span<const float> pz, std::span<const float> nx,
                        std::span<const float> ny, std::span<const float> nz, std::span<float> r, std::span<float> g, std::span<float> b,
                        const SampleOptions& o, bool general, const float* fogScale, float fogG, const float* lightT) const {
    const std::size_t count = px.size();
    if (py.size() != count || pz.size() != count || nx.size() != count || ny.size() != count || nz.size() != count ||
        r.size() < count || g.size() < count || b.size() < count)
        NIMBUS_THROW(InvalidArgument(std::string(fogScale ? "ProbeVolume::inScatteringBatch"
                                                 : general ? "ProbeVolume::irradianceBatchGeneral"
                                                           : "ProbeVolume::irradianceBatch") +
                                     ": arrays: expected equal sizes (" + std::to_string(count) + ")"));
    if (count == 0) return;
#if !NIMBUS_VECTOR_KERNEL
    for (std::size_t i = 0; i < count; ++i) {
        const glm::vec3 e = fogScale ? inScatteringStrided({px[i], py[i], pz[i]}, {nx[i], ny[i], nz[i]}, fogG, o, lightT ? lightT + i : nullptr, count)
                                     : irradianceScalar({px[i], py[i], pz[i]}, {nx[i], ny[i], nz[i]}, o);
        r[i] = e.r, g[i] = e.g, b[i] = e.b;
    }
#else
    static const std::vector<float> zeros(std::size_t(kMaxRuntimeCoefficients) * 9, 0.0f);
    static_assert(kMaxRuntimeLights <= kMaxRuntimeCoefficients * 9, "an unusable corner's visibility row reads zeros too");
    const bool layers = o.layer == Layer::Total && !mField.runtimeLights.empty();
    auto input = [&](std::size_t k) {
        const lattice::ProbeField& f = mField.level(k);
        KernelInput in{&f, nullptr, fogScale ? fogScale : mIrradianceScale.data(), zeros.data(), mBrickNeighbours[k].data(), mFallback.data(), o,
                       o.gradients && f.hasGradients, o.leakAware && f.hasDistances, layers ? f.runtimeLights.data() : nullptr,
                       layers ? int(f.runtimeLights.size()) : 0};
        in.fog = fogScale != nullptr;
        in.fogG = fogG;
        if (in.gradients) in.shAtLattice = mShAtLattice.data();
        in.edges = f.hasEdgeDistances;
        in.edgeRamp = lattice::kShadowEdgeRamp * float(mField.finestSpacing());
        in.general = general;
        return in;
    };
    const std::size_t lights = layers ? mField.runtimeLights.size() : 0;
    if (!layers) lightT = nullptr;
    if (mField.levels.empty()) {
        const Points pts{{px.data(), py.data(), pz.data(), nx.data(), ny.data(), nz.data()}, {r.data(), g.data(), b.data()}, count, lightT, count};
        irradianceKernel(input(0), pts);
        return;
    }
    // Several levels (Note [Levels]): each chunk of points is sorted by level (stable, so a
    // coherent batch stays coherent), and each level's points run the kernel on that level.
    constexpr std::size_t kChunk = 256;
    const float* const inputs[6] = {px.data(), py.data(), pz.data(), nx.data(), ny.data(), nz.data()};
    float* const outputs[3] = {r.data(), g.data(), b.data()};
    std::uint8_t level[kChunk];
    std::size_t order[kChunk], starts[kMaxProbeLevels + 2];
    float in[6][kChunk], out[3][kChunk];
    // The chunk's light transmittances in level order: per thread, so that a query neither
    // allocates (it cannot throw bad_alloc) nor puts 32 KiB more on the caller's stack.
    thread_local std::array<float, std::size_t(kMaxRuntimeLights) * kChunk> sortedT;
    for (std::size_t c0 = 0; c0 < count; c0 += kChunk) {
        const std::size_t m = std::min(kChunk, count - c0);
        // The page table for the whole chunk at once, else point by point, then levelAt where
        // it leaves the level open: the same operations as levelAt, so the same level for
        // every point.
        if (!mCellLevel.empty()) {
            const float* const p[3] = {px.data() + c0, py.data() + c0, pz.data() + c0};
            const std::uint8_t k = pageTableLevel(mField.layout.dims, mPageOrigin, mPageInvSpacing, mCellLevel.data(),
                                                  kMixedCell, p, m);
            if (k != kMixedCell) {
                const Points pts{{px.data() + c0, py.data() + c0, pz.data() + c0, nx.data() + c0, ny.data() + c0, nz.data() + c0},
                                 {r.data() + c0, g.data() + c0, b.data() + c0}, m, lightT ? lightT + c0 : nullptr, count};
                irradianceKernel(input(k), pts);
                continue;
            }
        }
        if (mCellLevel.empty()) std::fill(level, level + m, kMixedCell);
        else pageTableLevels(mField.layout.dims, mPageOrigin, mPageInvSpacing, mCellLevel.data(), kMixedCell,
                             px.data() + c0, py.data() + c0, pz.data() + c0, m, level);
        bool same = true;
        for (std::size_t i = 0; i < m; ++i) {
            if (level[i] == kMixedCell) level[i] = std::uint8_t(levelAt(glm::vec3(px[c0 + i], py[c0 + i], pz[c0 + i])));
            same &= level[i] == level[0];
        }
        if (same) { // one level for the whole chunk (common when coherent): no copies
            const Points pts{{px.data() + c0, py.data() + c0, pz.data() + c0, nx.data() + c0, ny.data() + c0, nz.data() + c0},
                             {r.data() + c0, g.data() + c0, b.data() + c0}, m, lightT ? lightT + c0 : nullptr, count};
            irradianceKernel(input(level[0]), pts);
            continue;
        }
        std::fill(std::begin(starts), std::end(starts), 0);
        for (std::size_t i = 0; i < m; ++i) ++starts[level[i] + 1];
        for (std::size_t k = 1; k < std::size(starts); ++k) starts[k] += starts[k - 1];
        std::size_t fill[kMaxProbeLevels + 1];
        std::copy(starts, starts + kMaxProbeLevels + 1, fill);
        for (std::size_t i = 0; i < m; ++i) order[fill[level[i]]++] = i;
        for (std::size_t j = 0; j < m; ++j)
            for (int a = 0; a < 6; ++a) in[a][j] = inputs[a][c0 + order[j]];
        if (lightT)
            for (std::size_t l = 0; l < lights; ++l)
                for (std::size_t j = 0; j < m; ++j) sortedT[l * kChunk + j] = lightT[l * count + c0 + order[j]];
        for (std::size_t k = 0; k <= mField.levels.size(); ++k) {
            const std::size_t s = starts[k], e = starts[k + 1];
            if (s == e) continue;
            const Points pts{{in[0] + s, in[1] + s, in[2] + s, in[3] + s, in[4] + s, in[5] + s}, {out[0] + s, out[1] + s, out[2] + s}, e - s,
                             lightT ? sortedT.data() + s : nullptr, kChunk};
            irradianceKernel(input(k), pts);
        }
        for (std::size_t j = 0; j < m; ++j)
            for (int a = 0; a < 3; ++a) outputs[a][c0 + order[j]] = out[a][j];
    }
#endif // NIMBUS_VECTOR_KERNEL
}

glm::vec3 ProbeVolume::irradiance(const glm::vec3& pos, const glm::vec3& normal, const SampleOptions& o) const {
    float r, g, b;
    irradianceBatch({&pos.x, 1}, {&pos.y, 1}, {&pos.z, 1}, {&normal.x, 1}, {&normal.y, 1}, {&normal.z, 1}, {&r, 1}, {&g, 1}, {&b, 1}, o);
    return {r, g, b};
}

} // namespace nimbus::runtime
