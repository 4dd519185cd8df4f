// nimbus/runtime/probe_volume.h — sampling a baked probe field at runtime.
//
// What engines link so that dynamic objects are lit by the baked probes: GLM and the C++
// standard library only (no Embree, OpenVDB, VTK, OpenImageIO or TBB). A ProbeVolume loads a
// .nprobe file (fully validated by nimbus::lattice) and answers, for world-space positions
// [m] and unit normals:
//   * irradiance(positionWS, normalWS) → RGB [W/m²];
//   * radianceSH(positionWS, normalWS, options, out) → the interpolated radiance SH (for PRT
//     objects, glossy shading; the normal only steers the leak-aware weights);
//   * inScattering(positionWS, viewDirWS, g) → what a fog there scatters towards the eye;
//   * batch forms over structure-of-arrays inputs.
// A field with runtime lights (nimbus/lattice/runtime_light.h) adds each one's direct light
// exactly at the query point, times its visibility interpolated with the SH's weights
// (SampleOptions::layer selects all of it or the baked SH alone; lightVisibility() gives the
// visibility itself, for shadowmask-style shading).
// A field with a sky layer (ProbeField::sky) can be relit under a brighter, dimmer or tinted
// sky without a rebake (relightSky).
// A multi-resolution field (ProbeField::levels) is sampled in the finest level refined at the
// point, found through each level's brick table (a page table).
// Interpolation is trilinear over the 8 surrounding probes, optionally extrapolating each
// along its gradient and weighting it by visibility (the bake's distance statistics) and the
// normal (leak-aware); outside the lattice positions clamp to it, or fade to a fallback
// ambient SH over a given distance.
//
// Loading also takes bytes in memory (fromBytes), and has exception-free forms (tryLoad,
// tryFromBytes) that return the message instead; nimbus_runtime.h is the same as a C API.
// The library builds with -fno-exceptions -fno-rtti: there the try* loaders are the way to
// load, and a broken precondition (the throws documented below) terminates with its message
// (docs/runtime.md, "Without exceptions or RTTI").
//
// Thread-safety: every query is const and may run on many threads at once; the only mutators,
// setFallback() and relightSky(), must not run concurrently with queries.
#pragma once

#include <nimbus/lattice/probe_field.h>

#include <glm/vec3.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace nimbus::runtime {

enum class Outside { Clamp, Fade };

using lattice::Layer;

struct SampleOptions {
    bool gradients = true;  ///< extrapolate along per-probe gradients when the file has them
    /// Visibility (Chebyshev) and normal weights; skips filled probes. On by default: it is far
    /// better than plain trilinear where walls separate differently lit spaces (two rooms, the
    /// courtyard, the level) and slightly worse in the Cornell box (docs/benchmarks.md).
    bool leakAware = true;
    Outside outside = Outside::Clamp;
    float fadeDistance = 1.0f; ///< [m] with Outside::Fade: blend to `fallback` over this distance
    Layer layer = Layer::Total; ///< with runtime lights: add their direct light, or the baked SH alone
};

struct LoadResult;

class ProbeVolume {
public:
    explicit ProbeVolume(lattice::ProbeField field);
    /// A .nprobe file, fully validated; throws nimbus::FileError naming the file and section.
    static ProbeVolume load(const std::filesystem::path& file);
    /// The same from the bytes of a .nprobe file in memory (an engine's pak entry; not kept);
    /// `name` starts every message.
    static ProbeVolume fromBytes(std::span<const std::uint8_t> bytes, const std::string& name = "probe data");
    /// load() and fromBytes() without exceptions reaching the caller: the volume or the message.
    static LoadResult tryLoad(const std::filesystem::path& file) noexcept;
    static LoadResult tryFromBytes(std::span<const std::uint8_t> bytes, const std::string& name = "probe data") noexcept;

    int order() const { return mField.order; }
    const lattice::ProbeField& field() const { return mField; }

    /// Fallback ambient radiance SH (order² RGB triples) used outside the lattice with Fade.
    void setFallback(std::vector<glm::vec3> sh);

    /// The lights this volume evaluates exactly (empty for a field without light layers).
    const std::vector<lattice::RuntimeLight>& runtimeLights() const { return mField.runtimeLights; }

    /// Interpolated radiance SH at a position (order² RGB triples into `out`). With
    /// Layer::Total each runtime light adds its direct light as a delta in its direction,
    /// (E·v) Y_k(ω), for PRT and glossy shading (irradiance() evaluates it exactly instead).
    void radianceSH(const glm::vec3& positionWS, const glm::vec3& normalWS, const SampleOptions& options,
                    std::span<glm::vec3> out) const;
    /// Irradiance [W/m²] at a point with a normal (the normal need not be unit length; a zero
    /// normal means +Y). Runs the batch kernel on one point, so it equals irradianceBatch()
    /// bit for bit.
    glm::vec3 irradiance(const glm::vec3& positionWS, const glm::vec3& normalWS, const SampleOptions& options = {}) const;

    /// Batch irradiance over structure-of-arrays positions and normals; outputs r, g, b arrays
    /// (at least as long as the inputs). The hot path: 8 points per SIMD block, and the
    /// points of a block that share a lattice cell are interpolated together (Note [Batch
    /// kernel] in probe_volume.cpp), so coherent batches (a raster over a surface) run
    /// fastest. A point's result does not depend on the other points of the batch.
    void irradianceBatch(std::span<const float> px, std::span<const float> py, std::span<const float> pz,
                         std::span<const float> nx, std::span<const float> ny, std::span<const float> nz,
                         std::span<float> r, std::span<float> g, std::span<float> b, const SampleOptions& options = {}) const;

    /// irradianceBatch on the batch kernel's general path alone: without its specialisations
    /// for plain sampling (no leak-aware weights, no light layers: Note [Plain cells]), as
    /// every point that needs those runs. The baseline bench_runtime measures the
    /// specialisations against in the same run, and what tests check them against (they
    /// agree to float rounding).
    void irradianceBatchGeneral(std::span<const float> px, std::span<const float> py, std::span<const float> pz,
                                std::span<const float> nx, std::span<const float> ny, std::span<const float> nz,
                                std::span<float> r, std::span<float> g, std::span<float> b, const SampleOptions& options = {}) const;

    /// The straightforward implementation, one point at a time: interpolate the radiance SH
    /// (radianceSH), then convolve with the clamped cosine and evaluate at the normal. The
    /// reference the batch kernel is tested and benchmarked against; agrees with it to float
    /// rounding.
    glm::vec3 irradianceScalar(const glm::vec3& positionWS, const glm::vec3& normalWS, const SampleOptions& options = {}) const;

    /// Fog lit by the probes: what a participating medium of Henyey–Greenstein asymmetry `g`
    /// (−1 < g < 1) at a point scatters towards the eye, per unit scattering coefficient
    /// [W·m⁻²·sr⁻¹], for a view ray of direction `viewDirWS` (eye → point; need not be unit
    /// length, not zero):
    ///     S(x, v) = ∫ p_HG(ω · v) L(x, ω) dω = Σ_l g^l Σ_m L_lm(x) Y_lm(v) + Σ_i vis_i E_i p_HG(ω_i · v)
    /// — the probes' baked radiance SH convolved with the phase (Funk–Hecke: the phase's zonal
    /// harmonics are g^l, so band l is scaled by g^l), and with Layer::Total each runtime light
    /// exactly, its irradiance E_i towards ω_i times its interpolated visibility (an area light as
    /// a delta at its vector irradiance's direction). The leak-aware weights use no normal: a
    /// point of a medium has none. A froxel's in-scattered radiance is σ_s · S; the engine
    /// integrates it along the view with the medium's transmittance (docs/runtime.md, "Fog").
    /// Throws InvalidArgument for g outside (−1, 1) or a zero or non-finite view direction.
    glm::vec3 inScattering(const glm::vec3& positionWS, const glm::vec3& viewDirWS, float g, const SampleOptions& options = {}) const;
    /// inScattering() over structure-of-arrays positions and view directions (a froxel grid);
    /// outputs r, g, b arrays at least as long as the inputs. Runs the batch kernel (Note
    /// [Batch kernel]) with the phase's zonal harmonics in place of the cosine's: the same
    /// values as one at a time to float rounding.
    void inScatteringBatch(std::span<const float> px, std::span<const float> py, std::span<const float> pz, std::span<const float> vx,
                           std::span<const float> vy, std::span<const float> vz, float g, std::span<float> r, std::span<float> gOut,
                           std::span<float> b, const SampleOptions& options = {}) const;
    /// inScattering() in a medium that is not thin for the runtime lights: light l's term is
    /// multiplied by `lightTransmittance[l]` (runtimeLights() order), the medium's own
    /// transmittance from the point towards that light: a volumetric shadow, from an engine's
    /// fog shadow map or, in the fog render, the media's exact optical depth (docs/fog.md).
    /// Without runtime lights, or with Layer::Baked, the same as inScattering(); throws
    /// InvalidArgument when `lightTransmittance` has fewer values than there are lights.
    glm::vec3 inScattering(const glm::vec3& positionWS, const glm::vec3& viewDirWS, float g, std::span<const float> lightTransmittance,
                           const SampleOptions& options = {}) const;
    /// The same over a batch, on the batch kernel: light l's term at point i is multiplied by
    /// `lightTransmittance[l · count + i]` (light-major); throws InvalidArgument when it is
    /// shorter than lights × count.
    void inScatteringBatch(std::span<const float> px, std::span<const float> py, std::span<const float> pz, std::span<const float> vx,
                           std::span<const float> vy, std::span<const float> vz, float g, std::span<float> r, std::span<float> gOut,
                           std::span<float> b, std::span<const float> lightTransmittance, const SampleOptions& options = {}) const;

    /// Each runtime light's visibility at a point, in [0, 1] (runtimeLights() order, into `out`,
    /// at least that long), interpolated with the weights the SH uses; with Outside::Fade,
    /// faded towards 1 (unshadowed) as the SH fades to the fallback.
    void lightVisibility(const glm::vec3& positionWS, const glm::vec3& normalWS, const SampleOptions& options, std::span<float> out) const;

    /// True when the file has a sky layer (the environment's direct light stored on its own).
    bool hasSky() const { return mField.hasSky; }
    /// Relights the probes under `scale` (RGB, each ≥ 0) times the sky they were baked with:
    /// each probe's SH becomes baked + (scale − 1) · sky, from the SH as loaded, so calls do
    /// not accumulate rounding. Exact for the sky's direct light; its bounced light keeps the
    /// baked intensity (docs/bake.md "Sky layer" measures what that costs). O(probes · n²).
    /// Throws InvalidArgument without a sky layer or for a negative or non-finite scale.
    void relightSky(const glm::vec3& scale);
    glm::vec3 skyScale() const { return mSkyScale; }
    /// The sky layer's irradiance at a point [W/m²]: the environment's direct light there at
    /// the current skyScale(), interpolated with the SH's weights (no gradients); zero without
    /// a sky layer. Part of irradiance(), not in addition to it.
    glm::vec3 skyIrradiance(const glm::vec3& positionWS, const glm::vec3& normalWS, const SampleOptions& options = {}) const;

    /// Memory held by the volume [bytes]: the probe field plus the kernel's tables.
    std::size_t bytes() const;

private:
    void batch(std::span<const float> px, std::span<const float> py, std::span<const float> pz, std::span<const float> nx,
               std::span<const float> ny, std::span<const float> nz, std::span<float> r, std::span<float> g, std::span<float> b,
               const SampleOptions& options, bool general, const float* fogScale = nullptr, float fogG = 0.0f,
               const float* lightTransmittance = nullptr) const;
    struct Corners; // the usable corners around a point and their weights (probe_volume.cpp)
    Corners corners(const glm::vec3& positionWS, const glm::vec3& normalWS, const SampleOptions& options) const;
    /// Runtime light `light`'s visibility interpolated with the corners' weights.
    float visibilityAt(const Corners& corners, std::size_t light) const;
    // inScatteringBatch(), light l's term at point i times lightTransmittance[l · count + i] when given.
    void fogBatch(std::span<const float> px, std::span<const float> py, std::span<const float> pz, std::span<const float> vx,
                  std::span<const float> vy, std::span<const float> vz, float g, std::span<float> r, std::span<float> gOut, std::span<float> b,
                  const SampleOptions& options, const float* lightTransmittance) const;
    // inScattering(), light l's term times transmittance[l · stride] when given.
    glm::vec3 inScatteringStrided(const glm::vec3& positionWS, const glm::vec3& viewDirWS, float g, const SampleOptions& options,
                                  const float* transmittance, std::size_t stride) const;
    /// Σ_l v_l · directIrradiance_l at a point (Layer::Total), scaled by (1 − fade).
    glm::vec3 runtimeDirect(const glm::vec3& positionWS, const glm::vec3& normalWS, const SampleOptions& options) const;

    /// mShAtLattice from the field's SH, gradients and offsets (with gradients).
    void shiftToLattice();
    /// The level a point is sampled from (lattice::ProbeField::levelAt, precomputed).
    std::size_t levelAt(const glm::vec3& positionWS) const;

    lattice::ProbeField mField;
    /// Per finer level, the constants levelAt needs.
    struct LevelLookup {
        glm::vec3 origin{0.0f};
        float invSpacing = 1.0f, edge = 0.0f;
        glm::vec3 last{0.0f};   ///< dims − 1 + edge
        glm::ivec3 maxBase{0};  ///< dims − 2
        glm::ivec3 brickDims{1};
    };
    Array<LevelLookup> mLevelLookup;
    /// Per level-0 cell (x + cx·(y + cy·z)), the level all of it samples, or kMixedCell (look
    /// the point up level by level); empty without levels or above kMaxPageTable cells.
    static constexpr std::uint8_t kMixedCell = 0xff;
    static constexpr std::uint64_t kMaxPageTable = 1ull << 22;
    Array<std::uint8_t> mCellLevel;
    /// Level 0's origin and inverse spacing in float, for the page table.
    glm::vec3 mPageOrigin{0.0f};
    float mPageInvSpacing = 1.0f;
    Array<glm::vec3> mFallback;
    Array<float> mIrradianceScale; ///< Â_l per coefficient (clamped cosine, band-wise)
    /// With gradients: per probe, SH − gradient · capture offset (n² × 3 floats), so that the
    /// kernel extrapolates from lattice positions (Note [Batch kernel]).
    Array<float> mShAtLattice;
    /// With a sky layer: every level's SH as loaded (lattice::levelSH), what relightSky starts from.
    Array<Array<float>> mBakedSH;
    glm::vec3 mSkyScale{1.0f};
    /// Per level, per allocated brick, the slots of the 8 bricks at +(0|1, 0|1, 0|1) (itself
    /// first; −1 when unallocated or outside), so that a cell finds its corners with one lookup.
    Array<Array<std::int32_t>> mBrickNeighbours;
};

/// What the exception-free loaders return: the volume, or the message the throwing ones would
/// have thrown (a nimbus::Error's text).
struct LoadResult {
    std::optional<ProbeVolume> volume;
    std::string error;
    explicit operator bool() const { return volume.has_value(); }
};

/// The batch kernel's width in points per SIMD block, for every volume: 0 (the default) runs
/// the widest the CPU has (16 lanes with AVX-512 on x86-64, else 8; 4 on aarch64), 8 keeps
/// the 8-lane kernel (to compare the two, as the tests do). Results agree to float rounding
/// whatever the width. Atomic: may be called while other threads sample.
void setBatchLanes(int lanes);
/// The width the batch kernel runs at now (4, 8 or 16; 1 where it is the scalar path).
int batchLanes();
/// The instruction set of the batch kernel's copy this CPU runs: "x86-64-v4" (AVX-512),
/// "x86-64-v3" (AVX2 and FMA), "x86-64" (the baseline), "aarch64" (NEON), "generic" (another
/// target's vector code) or "scalar" (the scalar path), for logs and tests.
const char* batchKernelIsa();

} // namespace nimbus::runtime
