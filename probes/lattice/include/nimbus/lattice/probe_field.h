// nimbus/lattice/probe_field.h — a baked lattice of SH irradiance probes, and its file format.
//
// Layout. Probes sit on an axis-aligned lattice: probe (i, j, k) is at
//     origin + spacing · (i, j, k)        [metres, world space, +Y up]
// for 0 ≤ i < dims.x etc. The lattice is stored in bricks of 4×4×4 probes; only allocated
// bricks hold data, so empty space costs one table entry per brick (a sparse bake allocates
// only the bricks a dynamic object can reach). Within a brick, probe (a, b, c) is slot
// a + 4b + 16c.
//
// Per probe: the radiance SH of the chosen order (RGB, the convention of nimbus/sh/basis.h),
// optionally its spatial gradient (∂/∂x, ∂/∂y, ∂/∂z of every RGB coefficient, per metre),
// flags (valid, relocated, filled by dilation), the capture offset of a relocated probe, and
// leak statistics: the mean and mean-squared hit distance in 54 direction bins (the 6 cube
// faces × 3×3, face order and orientation of nimbus/sh/cubemap.h), as DDGI keeps.
// With runtime lights (nimbus/lattice/runtime_light.h) the field also describes those lights
// and stores each one's visibility per probe; their direct light is then not in the SH.
// With a sky layer (the scene's environment `"bake": "layer"`) each probe also stores the
// environment's direct light as its own SH (`sky`, already included in `sh`), so that the
// sky's intensity and colour can change without a rebake (relightSky; docs/bake.md "Sky layer").
//
// Levels (multi-resolution). A field may hold finer levels where the bake measured that the
// lattice interpolates badly. Level k (1 ≤ k ≤ levels.size()) is a sparse lattice of spacing
// / 2^k that spans level 0's cells (levelsSpanCells, version 8 files): origin − spacing / 2
// and dims dims·2^k + 1, reaching the half cell between level 0's outermost probes and the
// faces of its cells, where the walls of a room that fills the bake domain stand (Note [Levels
// to the domain's faces]). Files of versions 3–7 span level 0's probes instead: the same
// origin and dims (dims − 1)·2^k + 1. Either way every probe of level k − 1 is also a point of
// level k. A level-k probe flagged kProbeRefined is the lowest corner of a
// cell that belongs to level k; a point is sampled from the finest level whose cell around
// it is so flagged (levelAt), else from level 0. Where a level's cells meet coarser ones, its
// probes on the shared faces hold the coarser level's trilinear interpolation there from the
// coarser probes they see (Note [Boundary probes]), so the trilinear field is continuous
// across every level boundary that no wall crosses (docs/probe-format.md).
// A finer level has the order, distances, runtime lights and sky layer of level 0, and no
// gradients.
//
// Note [Levels to the domain's faces]
// Level 0's probes sit at its cells' centres, half a spacing inside the bake domain's faces, and
// a point between the outermost probes and a face is sampled clamped to them. A room that fills
// the domain (the courtyard, the Cornell box) has its walls, floor and ceiling on those faces,
// so every point 2–30 cm from them lies in that half cell: there the courtyard read 23% mean
// error where the probes' own captures at the same points read 10%, and inside the probes'
// hull the sampled field is within 0.3 points of the captures. Levels that subdivide only the
// cells between level 0's probes cannot reach it. Finer levels therefore span level 0's cells:
// level 1's outer probes lie on the cells' faces, and the bake refines the half cells there by
// the same measured error as any other (bake/refine.h).
//
// Note [Boundary probes]
// A probe on a face between a level's refined cells and unrefined ones holds the coarser
// field there, not its own capture, or the field would jump across the face. Which coarser
// field: the trilinear interpolation of the corners of the coarser cell around it that it
// sees (no surface on the segment to their capture points), renormalised; all of them when it
// sees none. Where it sees all of them that is the coarser trilinear field itself, and the
// bilinear blend of such probes on the face reproduces it exactly: no seam. Where a wall
// crosses the coarser cell, the plain interpolation mixes both sides of the wall into a
// probe that is on one of them, and the finer cell then leaks it to every point near it
// (its own leak-aware weights see nothing wrong with the probe itself). Measured: a doorway
// point 2.7 cm under the level's roof read 38 W/m² against the reference's 3.8 through two
// boundary probes holding 70 across the roof where their own captures read 4.7, and points
// beside a ground-floor wall read 20% dark through boundary probes mixing in a probe behind
// it. Seen corners only, the main job's own 24-point error went 22.5% → 11.2%. The price is
// a step at the wall in the trilinear field, where the coarser field leaked anyway.
//
// Note [Bounded gradients]
// A sampler with gradients extrapolates each corner c of the point's cell from its capture
// point, L_c + G_c · (p − P_c), and then clamps every RGB coefficient to the range of that
// coefficient over the cell's usable corners (weighted or not) before blending: a min–max
// limiter, as MUSCL-type schemes bound reconstructed slopes. Unbounded, a gradient taken
// where the field falls off steeply (1/r² near a lamp, a shadow's edge) overshoots across
// the whole cell; bounded, a corner can pull the blend only as far as its neighbours already
// go. A zero gradient leaves the corner as it is (L_c is in the range), so the bake can drop
// gradients brick by brick (docs/bake.md "Gradients") without a seam in the sampling rule.
// The bake's sampler, the runtime's scalar path and its batch kernel apply the same rule.
//
// The .nprobe file (docs/probe-format.md) is versioned, little-endian, checksummed, and
// readable with the C++ standard library alone (this module needs only GLM and std).
//
// Thread-safety: a ProbeField is a value; concurrent const access is safe.
#pragma once

#include <nimbus/core/allocator.h>
#include <nimbus/core/checksum.h>
#include <nimbus/core/limits.h>
#include <nimbus/lattice/runtime_light.h>

#include <glm/vec3.hpp>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace nimbus::lattice {

inline constexpr int kBrickSize = 4;
inline constexpr int kProbesPerBrick = kBrickSize * kBrickSize * kBrickSize;
/// Distance bins per probe: 6 cube faces × 3×3 (version 4 files; versions 1–3 kept 2×2
/// quadrants, kLegacyDistanceBins, and are spread onto these bins when read).
inline constexpr int kDistanceBinsPerEdge = 3;
inline constexpr int kDistanceBins = 6 * kDistanceBinsPerEdge * kDistanceBinsPerEdge;
inline constexpr int kLegacyDistanceBins = 24;
/// How far beyond a level's outer faces a point still belongs to it [cells]: the rounding of
/// (p − origin) / spacing for points on those faces, not a region of its own.
inline constexpr double kLevelEdge = 1e-3;

enum ProbeFlags : std::uint8_t {
    kProbeValid = 1u << 0,     ///< captured outside geometry (possibly after relocation)
    kProbeRelocated = 1u << 1, ///< captured at position + offset
    kProbeFilled = 1u << 2,    ///< invalid; its SH was filled from valid neighbours
    kProbeRefined = 1u << 3,   ///< (levels ≥ 1) the cell whose lowest corner this is belongs to this level
};

struct LatticeLayout {
    glm::dvec3 origin{0.0};    ///< position of probe (0, 0, 0) [m]
    double spacing = 1.0;      ///< distance between neighbouring probes [m]
    glm::ivec3 dims{1, 1, 1};  ///< probes along each axis

    glm::ivec3 brickDims() const { return (dims + glm::ivec3(kBrickSize - 1)) / kBrickSize; }
    /// Entry of brick `b` (brick coordinates, each below brickDims()) in ProbeField::brickTable:
    /// b.x + bx·(b.y + by·b.z). The static form takes brickDims() precomputed, for hot loops.
    static std::size_t brickIndex(const glm::ivec3& b, const glm::ivec3& brickDims) {
        return std::size_t(b.x) + std::size_t(brickDims.x) * (std::size_t(b.y) + std::size_t(brickDims.y) * std::size_t(b.z));
    }
    std::size_t brickIndex(const glm::ivec3& b) const { return brickIndex(b, brickDims()); }
    glm::dvec3 position(const glm::ivec3& p) const { return origin + spacing * glm::dvec3(p); }
    bool contains(const glm::ivec3& p) const {
        return p.x >= 0 && p.y >= 0 && p.z >= 0 && p.x < dims.x && p.y < dims.y && p.z < dims.z;
    }
};

/// The storage of a field's values in a file (docs/probe-format.md "Encodings"): the SH,
/// gradients, sky layer, distance statistics, light visibility and shadow-edge distances of
/// every level. Capture offsets, flags and the lights stay as they are.
///   * Float32: binary32, as computed (versions 1 to 8).
///   * Half: binary16 times a power-of-two scale per section (version 9), chosen so that the
///     section's largest magnitude lands in [2¹⁴, 2¹⁵): no value overflows whatever the
///     units (a 10⁵ W/m² sun), each keeps 11 significant bits (relative error ≤ 2⁻¹¹ from the
///     section's maximum down to 2⁻²⁸ of it; absolute ≤ 2⁻²⁸ of the maximum below), and a
///     field already rounded rounds to itself. Half the bytes of Float32.
///   * HalfD8: Half, but the distance statistics (three quarters of a Float32 probe's bytes)
///     as two bytes a bin: the mean μ in 255 steps over [0, 2 × the level's spacing] (the
///     bake's clamp) and the standard deviation √(μ₂ − μ²) in 255 steps over [0, spacing];
///     μ₂ is rebuilt as μ² + σ². A third of Float32's bytes on an L2 field with light layers.
///   * Q8D8: HalfD8, but the SH and the sky layer as 8-bit codes of each coefficient's ratio
///     to its probe's L0 (per channel; L0 itself as Half), with a power-of-two scale per
///     brick, coefficient and channel: the ratio of a non-negative function's coefficient to
///     L0 is bounded (by √(2l + 1)), so every probe keeps 7 to 8 bits relative to its own
///     brightness, a dark probe beside a bright one too. 10 instead of 18 bytes a coefficient
///     row. Gradients, visibility and edge distances as Half.
enum class Encoding : std::uint8_t { Float32 = 0, Half = 1, HalfD8 = 2, Q8D8 = 3 };
/// "f32", "f16", "f16-d8", "q8-d8" (what --encoding takes).
const char* encodingName(Encoding e);

/// How a file lays out the SH-shaped sections of an order-3 field (its SH, gradients and sky
/// layer; docs/probe-format.md "ZH3"), beside its Encoding:
///   * Full: every coefficient, as the field holds them.
///   * Zh3: per probe and colour channel L0, L1 and one zonal L2 coefficient z along the
///     probe's luminance-weighted L1 direction d (Roughton, "ZH3: quadratic zonal harmonics",
///     Activision 2024, the shared-axis form): z = Σ_m √(4π/5) Y₂ₘ(d) c₂ₘ, the least-squares
///     zonal lobe along d, and back c₂ₘ = z √(4π/5) Y₂ₘ(d). Gradients likewise (z's gradient
///     along the same d). 5 of 9 rows. The reader rebuilds all nine, so the runtime samples
///     a ZH3 file as fast as any other. d is computed from the stored L1, so the writer and
///     the reader agree on it; with Half the rebuilt field rounds to itself on a rewrite.
enum class ShLayout : std::uint8_t { Full = 0, Zh3 = 1 };
/// "l2" or "zh3".
const char* shLayoutName(ShLayout l);
/// What --encoding calls an encoding in a layout: encodingName, prefixed "zh3-" for ZH3.
std::string encodingLabel(Encoding e, ShLayout l);

class ProbeField {
public:
    int order = 3;
    LatticeLayout layout;
    bool hasGradients = false;
    bool hasDistances = false;
    bool hasSky = false;        ///< the sky layer (`sky`); set before allocate()
    /// Each runtime light's signed shadow-edge distance per probe (`edgeDistance`); set before
    /// allocate(). Files before version 7 have none: the samplers then blend the visibility.
    bool hasEdgeDistances = false;
    /// The finer levels span level 0's cells (half a spacing beyond its outermost probes), as
    /// bakes since version 8 files make them; false for levels of older files, which span its
    /// probes (the file comment). levelLayout depends on it; set before adding levels.
    bool levelsSpanCells = false;
    /// How a file stores the probes' values (Encoding; version 9 files for all but Float32).
    /// Read from the file, kept by a rewrite; applyEncoding rounds a field in memory to it.
    Encoding encoding = Encoding::Float32;
    /// How a file lays out the SH (ShLayout; Zh3 needs order 3 and an encoding other than
    /// Float32). Read from the file, kept by a rewrite, applied by applyEncoding.
    ShLayout shLayout = ShLayout::Full;
    std::string bakeParameters; ///< JSON text describing how it was baked
    /// The lights a sampler evaluates exactly (at most kMaxRuntimeLights); set before allocate().
    std::vector<RuntimeLight> runtimeLights;

    /// The finer levels, level k at levels[k − 1] (the file comment); empty for one level.
    /// Each is a ProbeField whose own `levels` is empty.
    Array<ProbeField> levels;

    /// Brick b (x + bx·(y + by·z) over brickDims) → slot in the data arrays, or −1.
    Array<std::int32_t> brickTable;
    /// Slot → brick coordinates.
    Array<glm::ivec3> bricks;

    // Per probe slot (slot · kProbesPerBrick + local index):
    Array<float> sh;        ///< n² × 3 floats per probe (r, g, b per coefficient)
    Array<float> gradients; ///< n² × 3 (rgb) × 3 (xyz) per probe: [coeff][channel][axis]
    Array<std::uint8_t> flags;
    Array<float> offsets;   ///< 3 per probe [m]
    Array<float> distances; ///< kDistanceBins × 2 (mean, mean of squares) per probe [m, m²]
    Array<float> visibility; ///< runtimeLights.size() per probe, each in [0, 1]
    /// With hasEdgeDistances, runtimeLights.size() per probe: the signed distance from the
    /// probe to the edge of the light's shadow, across the light's direction [m], clamped to ±
    /// this level's spacing (positive lit, negative shadowed; 0 for sphere and rect lights,
    /// which blend their visibility). lattice/runtime_light.h, Note [Shadow edges].
    Array<float> edgeDistance;
    /// With hasSky, n² × 3 floats per probe as `sh`: the part of `sh` that is the environment's
    /// direct light (its radiance over the directions the probe sees it in), as baked.
    Array<float> sky;

    /// Allocates `allocated` bricks (brick coordinates), zero-filling every array.
    void allocate(std::span<const glm::ivec3> allocated);
    void allocate(std::initializer_list<glm::ivec3> allocated) { allocate(std::span<const glm::ivec3>(allocated.begin(), allocated.size())); }

    int coefficientCount() const { return order * order; }
    std::size_t probeCapacity() const { return bricks.size() * kProbesPerBrick; }
    /// Data index of lattice probe p, or −1 if its brick is not allocated (or p is outside).
    std::int64_t probeIndex(const glm::ivec3& p) const;
    /// Lattice coordinates of data index `index`.
    glm::ivec3 probeCoord(std::size_t index) const;
    /// The flags a sampler accepts: measured probes only when leak-aware (a filled probe is a
    /// guess from its neighbours, possibly across a wall), else measured and filled ones.
    static std::uint8_t usableFlags(bool leakAware) {
        return leakAware ? std::uint8_t(kProbeValid) : std::uint8_t(kProbeValid | kProbeFilled);
    }
    /// Data index of corner `c` (bit 0: +x, bit 1: +y, bit 2: +z) of the lattice cell whose
    /// lowest corner is `base`, or −1 when that probe is not allocated or has none of `accepted`.
    std::int64_t cornerProbe(const glm::ivec3& base, int c, std::uint8_t accepted) const {
        const std::int64_t idx = probeIndex(base + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1));
        return idx >= 0 && (flags[std::size_t(idx)] & accepted) ? idx : -1;
    }
    /// cornerProbe for all 8 corners at once, into `out`, with the brick dims computed once
    /// (the bake's gather runs this at every surface hit of every bounce pass).
    void cornerProbes(const glm::ivec3& base, std::uint8_t accepted, std::int64_t out[8]) const {
        const glm::ivec3 bd = layout.brickDims();
        for (int c = 0; c < 8; ++c) {
            const glm::ivec3 p = base + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
            out[c] = -1;
            if (!layout.contains(p)) continue;
            const std::int32_t slot = brickTable[LatticeLayout::brickIndex(p / kBrickSize, bd)];
            if (slot < 0) continue;
            const glm::ivec3 l = p % kBrickSize;
            const std::int64_t idx = std::int64_t(slot) * kProbesPerBrick + l.x + kBrickSize * (l.y + kBrickSize * l.z);
            if (flags[std::size_t(idx)] & accepted) out[c] = idx;
        }
    }
    /// True if `index` is a real lattice probe (bricks on the boundary have padding slots).
    bool inLattice(std::size_t index) const { return layout.contains(probeCoord(index)); }

    float* shOf(std::size_t index) { return sh.data() + index * std::size_t(coefficientCount()) * 3; }
    const float* shOf(std::size_t index) const { return sh.data() + index * std::size_t(coefficientCount()) * 3; }
    float* gradientOf(std::size_t index) { return gradients.data() + index * std::size_t(coefficientCount()) * 9; }
    const float* gradientOf(std::size_t index) const { return gradients.data() + index * std::size_t(coefficientCount()) * 9; }
    float* visibilityOf(std::size_t index) { return visibility.data() + index * runtimeLights.size(); }
    const float* visibilityOf(std::size_t index) const { return visibility.data() + index * runtimeLights.size(); }
    float* edgeDistanceOf(std::size_t index) { return edgeDistance.data() + index * runtimeLights.size(); }
    const float* edgeDistanceOf(std::size_t index) const { return edgeDistance.data() + index * runtimeLights.size(); }
    float* skyOf(std::size_t index) { return sky.data() + index * std::size_t(coefficientCount()) * 3; }
    const float* skyOf(std::size_t index) const { return sky.data() + index * std::size_t(coefficientCount()) * 3; }

    std::size_t bytes() const; ///< memory held by the data arrays, every level's

    /// The spacing of the finest level [m] (this one's without levels).
    double finestSpacing() const { return levels.empty() ? layout.spacing : levels.back().layout.spacing; }
    /// Level k: 0 is this field, k ≥ 1 levels[k − 1].
    const ProbeField& level(std::size_t k) const { return k == 0 ? *this : levels[k - 1]; }
    ProbeField& level(std::size_t k) { return k == 0 ? *this : levels[k - 1]; }
    /// The level a point is sampled from: the finest whose cell around `p` is refined (the
    /// cell of the lattice coordinates' floor, clamped to the last cell as the samplers do);
    /// 0 when none is, or outside the lattice. `Vec` is glm::vec3 (the runtime's float
    /// arithmetic) or glm::dvec3 (the bake's).
    template <class Vec> std::size_t levelAt(const Vec& p) const {
        using T = typename Vec::value_type;
        for (std::size_t k = levels.size(); k >= 1; --k) {
            const ProbeField& f = levels[k - 1];
            const LatticeLayout& L = f.layout;
            glm::ivec3 base;
            bool inside = true;
            for (int a = 0; a < 3 && inside; ++a) {
                const T g = (p[a] - T(L.origin[a])) * T(1.0 / L.spacing);
                // A point on the lattice's outer faces is inside up to rounding (kLevelEdge cells).
                inside = g >= -T(kLevelEdge) && g <= T(L.dims[a] - 1) + T(kLevelEdge); // false for NaN
                if (inside) base[a] = std::min(int(std::max(g, T(0))), std::max(0, L.dims[a] - 2));
            }
            if (!inside) continue;
            const std::int64_t i = f.probeIndex(base);
            if (i >= 0 && (f.flags[std::size_t(i)] & kProbeRefined)) return k;
        }
        return 0;
    }
    /// Level `k`'s layout for this field's: spacing / 2^k, and with levelsSpanCells origin −
    /// spacing / 2 and dims dims·2^k + 1, else this origin and dims (dims − 1)·2^k + 1.
    LatticeLayout levelLayout(int k) const;
    /// Where level 0's origin lies in level k's coordinates (k ≥ 1): 2^(k−1) with
    /// levelsSpanCells, else 0. Level k's probe j is at level 0's (j − levelShift(k)) / 2^k.
    int levelShift(int k) const { return levelsSpanCells && k >= 1 ? 1 << (k - 1) : 0; }
};

/// Note [Bounded gradients]: the range of each of a probe's n² × 3 SH values over the probes
/// `cell[0 … count)` (count ≥ 1, data indices of `field`), into `lo` and `hi`. `T` is float
/// (the runtime) or double (the bake's sampler); either gives the same range.
template <class T>
void coefficientRange(const ProbeField& field, const std::size_t* cell, int count, T* lo, T* hi) {
    for (int j = 0; j < 3 * field.coefficientCount(); ++j) {
        lo[j] = hi[j] = T(field.shOf(cell[0])[j]);
        for (int e = 1; e < count; ++e) {
            const T b = T(field.shOf(cell[e])[j]);
            lo[j] = std::min(lo[j], b);
            hi[j] = std::max(hi[j], b);
        }
    }
}

/// Writing a .nprobe file: writeProbeFile in nimbus/lattice/probe_file_writer.h.
/// Version 1 files have no runtime lights, version 2 files no levels, versions 1 to 4 no sky
/// layer, versions 1 to 5 no sphere or rect runtime lights; a field is written as the oldest
/// version that holds it, so that older readers read it. Reads versions 1 to 8.
/// Reads and fully validates a .nprobe file (magic, version, sizes, bounds, checksum).
/// Throws nimbus::FileError naming the file and the section that is wrong.
ProbeField readProbeFile(const std::filesystem::path& path);
/// The same from bytes in memory (`name` is used in messages).
ProbeField parseProbeFile(std::span<const std::uint8_t> bytes, const std::string& name);

/// What the exception-free readers return: the field, or the message the throwing ones throw.
struct ParseResult {
    std::optional<ProbeField> field;
    std::string error;
    explicit operator bool() const { return field.has_value(); }
};
/// readProbeFile and parseProbeFile without throwing (they are these, then a throw): builds
/// with -fno-exceptions. Only running out of memory escapes (std::bad_alloc, or termination
/// without exceptions).
ParseResult tryReadProbeFile(const std::filesystem::path& path);
ParseResult tryParseProbeFile(std::span<const std::uint8_t> bytes, const std::string& name);
std::vector<std::uint8_t> serializeProbeFile(const ProbeField& field);

/// Rounds every value `field.encoding` stores (every level) to what its file will hold, and
/// projects the SH onto `field.shLayout`, so that what a bake measures and reports is what the
/// file gives back, bit for bit. Float32 and Full: nothing. Throws InvalidArgument for Zh3 on
/// a field of another order than 3 or with Float32 (serializeProbeFile likewise).
void applyEncoding(ProbeField& field);

/// FNV-1a 64-bit hash (the file checksum; nimbus/core/checksum.h).
using nimbus::fnv1a64;

/// The distance bin of a direction (not zero): its cube face (the nimbus/sh/cubemap.h
/// convention) × a 3×3 grid on the face, row-major from the face's top left. Three a side
/// rather than the 2×2 quadrants of versions 1–3: a wall seen at a slant no longer shares a
/// bin with grazing hits far beyond it (docs/bake.md "Leak statistics").
int distanceBin(const glm::dvec3& dir);

/// One SH coefficient relit under a sky `scale` times the baked one: sh + (scale − 1) · sky,
/// computed in double and rounded once, so that relighting from the baked values is exact to
/// float rounding whatever scale came before.
inline float relitCoefficient(float sh, float sky, float scale) {
    return float(double(sh) + (double(scale) - 1.0) * double(sky));
}
/// Each level's SH (level k at [k]): what relightSky relights from, kept as baked.
Array<Array<float>> levelSH(const ProbeField& field);
/// Relights `field` (every level) in place under `scale` (RGB) times the sky it was baked
/// with: each probe's SH becomes baked + (scale − 1) · sky, from `baked` = levelSH() of the
/// field as baked. Exact where the bake had no bounce (the SH is linear in the sky); with
/// bounces the sky's bounced light keeps its baked intensity (docs/bake.md "Sky layer").
/// Throws InvalidArgument when the field has no sky layer, `baked` differs in shape, or a
/// scale is negative or not finite.
void relightSky(ProbeField& field, const Array<Array<float>>& baked, const glm::vec3& scale);
/// The 2×2-quadrant bin of versions 1–3 (cube face × quadrant).
int legacyDistanceBin(const glm::dvec3& dir);

} // namespace nimbus::lattice
