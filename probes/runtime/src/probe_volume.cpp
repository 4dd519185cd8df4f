#include <nimbus/runtime/probe_volume.h>

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/lattice/leak_weights.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <array>
#include <atomic>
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
// The batch irradiance runs blocks of 8 points (16 with AVX-512, 4 on aarch64), one point per
// SIMD lane (GCC vector extensions; compiled for AVX-512, AVX2+FMA and baseline x86-64 and
// chosen at run time: Note [Kernel copies]).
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
// With AVX-512 the kernel runs 16 lanes (512 bits) instead (Note [Wide blocks]).
#if defined(__aarch64__)
constexpr int kBaseLanes = 4;
#else
constexpr int kBaseLanes = 8;
#endif
// The lane types of a W-lane block: a member typedef, since GCC drops vector_size on a type
// that depends on a template parameter.
template <int W>
struct LaneTypes;
template <>
struct LaneTypes<4> {
    typedef float V __attribute__((vector_size(16)));
    typedef std::int32_t VI __attribute__((vector_size(16)));
    typedef double VD __attribute__((vector_size(32)));
};
template <>
struct LaneTypes<8> {
    typedef float V __attribute__((vector_size(32)));
    typedef std::int32_t VI __attribute__((vector_size(32)));
    typedef double VD __attribute__((vector_size(64)));
};
template <>
struct LaneTypes<16> {
    typedef float V __attribute__((vector_size(64)));
    typedef std::int32_t VI __attribute__((vector_size(64)));
    typedef double VD __attribute__((vector_size(128)));
};
template <int W>
using VecF = typename LaneTypes<W>::V;
template <int W>
using VecI = typename LaneTypes<W>::VI;
#define NIMBUS_LANE_TYPES(W)                                                                                           \
    using V [[maybe_unused]] = VecF<W>;                                                                                \
    using VI [[maybe_unused]] = VecI<W>;                                                                               \
    [[maybe_unused]] constexpr int kLanes = W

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

struct Points {
    const float* in[6]; // px, py, pz, nx, ny, nz
    float* out[3];      // r, g, b
    std::size_t count;
    // Fog's volumetric shadow: light l's term at point i times lightT[l · lightStride + i].
    const float* lightT = nullptr;
    std::size_t lightStride = 0;
};

// Note [Kernel copies]
// The kernel's code is compiled once per instruction set, each copy in a namespace of its own
// under `#pragma GCC target` (clang: a pragma attribute), and chosen at run time by a CPU check:
// AVX-512 (x86-64-v4) runs 16-lane blocks (Note [Wide blocks]) or 8-lane ones, AVX2 (x86-64-v3)
// and the baseline 8-lane ones. Not GCC's target_clones on the entry point: GCC 12 lowers the
// vector operations of the functions it inlines there for the baseline target before it knows
// the clone's, so its 512-bit comparisons became lane-by-lane scalar code (seen in the
// disassembly; 8-lane blocks ran 3% faster as copies too). Other targets (aarch64) compile one copy for the target. The check is an
// ordinary call on first use, not an ifunc resolver, so ThreadSanitizer builds run it too.
//
// Note [Wide blocks]
// AVX-512 machines run blocks of 16 lanes in 512-bit registers: an FMA there does the work of
// two 256-bit ones at the same throughput on this project's machines (measured in bench_runtime:
// BM_FmaPeak at both widths). A block straddles a cell boundary more often (15/34 of a screen
// raster's blocks against 7/34), and a straddling block takes a second pass, but a pass costs
// about what an 8-lane one does. setBatchLanes(8) keeps 8-lane blocks (the tests compare the two).
// -DNIMBUS_KERNEL_COPIES=0 compiles the baseline copy alone (the fuzz build: its sanitizers
// make each copy slow to compile, and what it checks is the same code in every copy).
#if !defined(NIMBUS_KERNEL_COPIES)
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define NIMBUS_KERNEL_COPIES 1
#else
#define NIMBUS_KERNEL_COPIES 0
#endif
#endif

#if NIMBUS_KERNEL_COPIES
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("arch=x86-64-v4"))), apply_to = function)
#pragma clang attribute push(__attribute__((min_vector_width(512))), apply_to = function) // else clang splits 512-bit vectors
#else
#pragma GCC push_options
#pragma GCC target("arch=x86-64-v4")
#endif
namespace v4 {
#include "batch_kernel.inl"
void kernel8(const KernelInput& in, const Points& pts) { runKernel<8>(in, pts); }
void kernel16(const KernelInput& in, const Points& pts) { runKernel<16>(in, pts); }
} // namespace v4
#if defined(__clang__)
#pragma clang attribute pop
#pragma clang attribute pop
#pragma clang attribute push(__attribute__((target("arch=x86-64-v3"))), apply_to = function)
#else
#pragma GCC pop_options
#pragma GCC push_options
#pragma GCC target("arch=x86-64-v3")
#endif
namespace v3 {
#include "batch_kernel.inl"
void kernel8(const KernelInput& in, const Points& pts) { runKernel<8>(in, pts); }
} // namespace v3
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif
#endif // NIMBUS_KERNEL_COPIES

namespace baseline {
#include "batch_kernel.inl"
void kernel(const KernelInput& in, const Points& pts) { runKernel<kBaseLanes>(in, pts); }
} // namespace baseline

std::atomic<int> gBatchLanes{0}; // setBatchLanes(): 0 is the widest the CPU runs

#if NIMBUS_KERNEL_COPIES
enum class Isa { Baseline, V3, V4 };
Isa cpuIsa() {
    static const Isa isa = [] {
        if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw") &&
            __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
            __builtin_cpu_supports("bmi2"))
            return Isa::V4;
        if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2"))
            return Isa::V3;
        return Isa::Baseline;
    }();
    return isa;
}
#endif

void runIrradianceKernel(const KernelInput& in, const Points& pts) {
#if NIMBUS_KERNEL_COPIES
    switch (cpuIsa()) {
    case Isa::V4: // leak-aware weights stay at 8 lanes: their per-lane loads are slower at 16
        batchLanes() == 16 && !in.leak ? v4::kernel16(in, pts) : v4::kernel8(in, pts);
        return;
    case Isa::V3: v3::kernel8(in, pts); return;
    case Isa::Baseline: break;
    }
#endif
    baseline::kernel(in, pts);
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
        constexpr int kLanes = kBaseLanes;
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
        runIrradianceKernel(input(0), pts);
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
                runIrradianceKernel(input(k), pts);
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
            runIrradianceKernel(input(level[0]), pts);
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
            runIrradianceKernel(input(k), pts);
        }
        for (std::size_t j = 0; j < m; ++j)
            for (int a = 0; a < 3; ++a) outputs[a][c0 + order[j]] = out[a][j];
    }
#endif // NIMBUS_VECTOR_KERNEL
}

#if NIMBUS_VECTOR_KERNEL
void setBatchLanes(int lanes) { gBatchLanes.store(lanes, std::memory_order_relaxed); }

// 16 on AVX-512 unless setBatchLanes(8), else kBaseLanes.
int batchLanes() {
#if NIMBUS_KERNEL_COPIES
    if (cpuIsa() == Isa::V4 && gBatchLanes.load(std::memory_order_relaxed) != kBaseLanes) return 16;
#endif
    return kBaseLanes;
}

const char* batchKernelIsa() {
#if NIMBUS_KERNEL_COPIES
    switch (cpuIsa()) {
    case Isa::V4: return "x86-64-v4";
    case Isa::V3: return "x86-64-v3";
    case Isa::Baseline: break;
    }
    return "x86-64";
#elif defined(__aarch64__)
    return "aarch64";
#elif defined(__x86_64__)
    return "x86-64";
#else
    return "generic";
#endif
}
#else
void setBatchLanes(int) {}
int batchLanes() { return 1; }
const char* batchKernelIsa() { return "scalar"; }
#endif

glm::vec3 ProbeVolume::irradiance(const glm::vec3& pos, const glm::vec3& normal, const SampleOptions& o) const {
    float r, g, b;
    irradianceBatch({&pos.x, 1}, {&pos.y, 1}, {&pos.z, 1}, {&normal.x, 1}, {&normal.y, 1}, {&normal.z, 1}, {&r, 1}, {&g, 1}, {&b, 1}, o);
    return {r, g, b};
}

} // namespace nimbus::runtime
