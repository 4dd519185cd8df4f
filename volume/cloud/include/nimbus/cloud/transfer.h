// nimbus/cloud/transfer.h — diffuse precomputed radiance transfer of a cloud (Sloan, Kautz &
// Snyder 2002), its storage as OpenVDB grids, and relighting.
//
// For distant lighting L(ω) = Σ_k L_k Y_k(ω) (radiance arriving from direction ω; SH as in
// nimbus/sh/basis.h), the radiance the medium scatters at voxel x, the same towards every
// direction since the phase function is isotropic, is
//     J(x) = Σ_k t_k(x) L_k,
// with the transfer vector t(x) = t⁰(x) + t¹(x) + … :
//     t⁰_k(x)   = a/(4π) ∫ Y_k(ω) Tr(x, ω) dω                      (direct, self-shadowed)
//     tᵇ⁺¹_k(x) = a/(4π) ∫ ∫₀^∞ Tr(x, x+sω) σ_t(x+sω) tᵇ_k(x+sω) ds dω   (one more bounce)
// where Tr(x, ω) is the transmittance from x to the medium's edge along ω.
//
// Both integrals run as sweeps (Note [Sweeps] in transfer.cpp): for each of D directions,
// layer by layer through the box against the light, each voxel taking its upstream value by
// bilinear interpolation in the layer before, with the exact exponential of each step's
// optical depth (stable from optical depth 0 to ∞). The bounces stop once the estimated rest
// of the series is less than `tolerance` of the transfer so far (band 0, summed over voxels).
//
// Thread-safety: precomputeTransfer() runs on the caller's TBB arena; results are
// bit-identical whatever the thread count.
#pragma once

#include <nimbus/cloud/medium.h>
#include <nimbus/cloud/render.h>
#include <nimbus/sh/coeffs.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <vector>

namespace nimbus::cloud {

struct TransferOptions {
    int order = 4;             ///< SH order n (n² coefficients); 1 to 8
    /// A safety net on the scattering bounces after the direct transfer: the iteration stops at
    /// `tolerance`, and reaching this cap first leaves the report's `converged` false.
    int maxBounces = 256;
    /// Stop once the rest of the series is estimated below this fraction of the transfer so
    /// far. The estimate is the geometric tail of the last two bounces, added · r / (1 − r)
    /// with r = added_b / added_{b−1}: at albedo 0.99 bounces shrink slowly, and stopping when
    /// one bounce adds less than the tolerance left 5× the tolerance behind on a test sphere
    /// (0.53% against 0.09% now: CloudTransfer.BouncesRunToTheToleranceNotTheCap).
    double tolerance = 1e-3;
    /// Directions of the sweeps (a Fibonacci set, equal weights); 0 = max(64, 4 n²). Direct
    /// and bounce sweeps use the same set: then light that does not escape in one bounce is
    /// exactly what the next scatters, and no energy is created (the volume furnace holds to
    /// float rounding); a different set would be off by its quadrature error.
    int directions = 0;
    /// Precompute (and store) on a grid this many times finer per axis than the medium's:
    /// refineMedium(), an odd factor. 1 = the medium's own voxels; 0 = automatic, the smallest
    /// odd factor that brings the densest voxel to at most kThickVoxel optical depths (capped at
    /// kMaxAutomaticRefinement and by kMaxMediumVoxels). One value of J per voxel cannot hold the lit skin of a voxel several
    /// optical depths thick, where the camera sees the cloud: measured on a sphere (docs/cloud.md,
    /// "Thick voxels"), the render is 2.5%, 17% and 47% too dark at 1, 3 and 10 optical depths
    /// per voxel unrefined. Memory and time grow with the cube of the factor.
    int refine = 1;
    /// Refuse (nimbus::InvalidArgument, before allocating) when transferMemory() exceeds this
    /// many bytes; 0 = no limit.
    std::uint64_t maxMemory = 0;
    /// Directions swept together, 1 to kMaxSweepGroup (Note [Sweep groups] in transfer.cpp):
    /// sweeps of the same major axis and sign share their reads of each voxel and its visit.
    /// 1 sweeps one direction at a time, the plain reference the grouped sweep is tested
    /// against (the same transfer to float rounding). Memory grows by a layer of n² floats per
    /// direction of a group.
    int sweepGroup = 8;
};

inline constexpr int kMaxSweepGroup = 8;

/// The precompute's peak memory [bytes] for a medium and options: per box voxel its extinction,
/// slot, refined density and one bounce's dense source (n² floats); per active voxel the
/// transfer so far, the last and the next bounce and the packed field (4 × n² floats); the
/// sweeps' layers (two of n² floats per cell of the largest face, per direction of a group,
/// and two shared). Checked
/// against the peak resident size on the Disney cloud (docs/cloud.md, "Memory").
std::uint64_t transferMemory(const Medium& medium, const TransferOptions& options);

/// The optical depth per voxel above which refine = 0 subdivides, and its largest factor.
inline constexpr double kThickVoxel = 0.75;
inline constexpr int kMaxAutomaticRefinement = 9;
/// The factor TransferOptions::refine = 0 chooses for a medium (as precomputed, after the
/// similarity relation).
int automaticRefinement(const Medium& medium);

struct BounceReport {
    int bounce = 0;       ///< 0 = direct transfer
    double added = 0.0;   ///< this bounce's band-0 transfer over all voxels / the total so far
    double remaining = 0.0; ///< the estimated rest of the series / the total so far (∞ when not shrinking)
    double seconds = 0.0;
};

struct TransferReport {
    std::vector<BounceReport> bounces;
    bool converged = false;
    std::size_t activeVoxels = 0;
    std::size_t boxVoxels = 0;
    int directions = 0;
    int refine = 1;                    ///< the factor used
    double maxVoxelOpticalDepth = 0.0; ///< densest voxel of the grid precomputed (after refining)
    double seconds = 0.0;
};

/// Transfer vectors of the active voxels (density > 0), in the medium's dense order.
///
/// Layout: blocks of 8 active voxels, coefficient-major within a block
/// (transfer[(a / 8) · 8n² + k · 8 + a % 8]), the last block padded with zeros, so that the
/// relight streams the array once with 8-voxel SIMD lanes and no shuffles. `runs` holds, per
/// block, the dense index of its first voxel when its 8 voxels are consecutive in the box
/// (the common case inside a cloud), else kScattered: the relight then reads one index per
/// block instead of one per voxel.
struct TransferField {
    static constexpr std::size_t kBlock = 8;
    static constexpr std::uint32_t kScattered = 0xffffffffu;
    Medium medium;                   ///< as precomputed (isotropic: see effectiveMedium())
    double g = 0.0;                  ///< the Henyey–Greenstein asymmetry before the similarity relation
    int order = 4;
    std::vector<std::uint32_t> active; ///< dense voxel index of each active voxel, ascending
    std::vector<float> transfer;       ///< see Layout
    std::vector<std::uint32_t> runs;   ///< per block: first dense index, or kScattered (see Layout)
    int bounces = 0;
    bool converged = false;

    int coefficientCount() const { return order * order; }
    std::size_t at(std::size_t activeIndex, int k) const {
        return (activeIndex / kBlock) * kBlock * std::size_t(coefficientCount()) + std::size_t(k) * kBlock + activeIndex % kBlock;
    }
    float value(std::size_t activeIndex, int k) const { return transfer[at(activeIndex, k)]; }
    std::size_t blockCount() const { return (active.size() + kBlock - 1) / kBlock; }
    /// Sizes `transfer` for `active` (zeros) and builds `runs`; call after `active` is set.
    void allocate() {
        transfer.assign(blockCount() * kBlock * std::size_t(coefficientCount()), 0.0f);
        runs.assign(blockCount(), kScattered);
        for (std::size_t b = 0; b < runs.size(); ++b) {
            const std::size_t a0 = b * kBlock;
            if (a0 + kBlock <= active.size() && active[a0 + kBlock - 1] - active[a0] == kBlock - 1) runs[b] = active[a0];
        }
    }
};

using BounceCallback = std::function<void(const BounceReport&)>;

/// Throws nimbus::InvalidArgument for an invalid medium or options.
TransferField precomputeTransfer(const Medium& medium, const TransferOptions& options, TransferReport& report,
                                 const BounceCallback& onBounce = {});

/// Writes the field as OpenVDB grids: `density` (float) and `transfer_00` … (one float grid
/// per coefficient, active voxels only), with metadata nimbus_order, nimbus_albedo,
/// nimbus_density_scale, nimbus_g, nimbus_bounces, nimbus_converged. Atomic (temporary file, then
/// rename). Throws nimbus::FileError.
void writeTransfer(const std::filesystem::path& file, const TransferField& field);
/// Reads what writeTransfer() wrote; throws nimbus::FileError naming the file and the grid or
/// metadata that is missing or wrong.
TransferField readTransfer(const std::filesystem::path& file);

/// Relighting: J_rgb = Σ_k t_k L_k for every active voxel, into `radiance` (3 floats per
/// voxel of the dense box; empty voxels untouched). `lighting` must have the field's order.
void relight(const TransferField& field, const sh::RadianceSH& lighting, std::vector<float>& radiance);

/// What renderCloud() needs to correct a delta sun's single scattering (Note [Forward
/// scattering] in render.h): the medium's own albedo, asymmetry and extinction, recovered from
/// the field's (similarity-scaled) albedo and g, and the true optical depth towards the sun of
/// every voxel, by one sweep through the field's grid (Note [Sweeps] in transfer.cpp). Relit
/// per frame as the sun moves: its cost is about one of the precompute's D direct sweeps.
/// Throws nimbus::InvalidArgument for a zero or non-finite direction or a negative irradiance.
SunScattering sunScattering(const TransferField& field, const DeltaSun& sun);

} // namespace nimbus::cloud
