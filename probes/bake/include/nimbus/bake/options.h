// nimbus/bake/options.h — what a bake is asked to do (BakeOptions) and what it reports
// (BakeReport). Units: metres, radiance SH in W·sr⁻¹·m⁻² (nimbus/sh/basis.h convention).
//
// Errors name the options by their field here (`BakeOptions::spacing`), never by a
// command-line flag: the `nimbus bake` command maps its flags onto these fields.
#pragma once

#include <nimbus/bake/distribution.h>
#include <nimbus/lattice/probe_field.h>
#include <nimbus/core/limits.h>
#include <nimbus/scene/scene.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace nimbus::bake {

enum class GradientKind { None, Lattice, Capture };
enum class Quality { Draft, Default, High };

/// The target error a quality stands for: what a bake with levels and no
/// BakeOptions::targetError refines its cells to (draft 25%, default 10%, high 5%).
constexpr double qualityTargetError(Quality q) { return q == Quality::Draft ? 0.25 : q == Quality::Default ? 0.1 : 0.05; }

/// The finer levels a quality's bake refines to its target error when neither the spacing nor
/// BakeOptions::levels is given: the presets are targets (docs/bake.md, "Levels").
inline constexpr int kQualityLevels = 2;

/// Largest probe count of one lattice (dims.x · dims.y · dims.z).
inline constexpr std::uint64_t kMaxLatticeProbes = 1ull << 26;

struct BakeOptions {
    Quality quality = Quality::Default;
    double spacing = 0.0;       ///< [m]; 0 = from quality (longest extent / 6, 12, 24)
    int order = 3;              ///< SH order, 1 to kMaxFileOrder
    int cubeRes = 0;            ///< 0 = from quality (8, 16, 32); 2 to 256
    int supersample = 1;        ///< 1 to 8
    int bounces = -1;           ///< most radiosity passes after pass 0 (they stop at `tolerance`); −1 = from quality (16, 32, 64)
    double tolerance = -1.0;    ///< per-probe change (and change still to come) to stop at, capture_pass.h; −1 = from quality (0.02, 0.01, 0.005)
    /// Lattice by default, kept only where measured to help (measuredGradients; docs/bake.md
    /// "Gradients"): a bake where they do not is written without them.
    GradientKind gradients = GradientKind::Lattice;
    /// With gradients: keep them only in the bricks where they measurably reduce the error
    /// (Note [Gradient keep], gradients.cpp), or (false) on every probe.
    bool measuredGradients = true;
    bool sparse = false;
    bool cacheBounceLights = true; ///< replay the bounce passes' hits, or keep the lights' irradiance at them, between passes (if it fits maxMemory)
    double sparseDistance = 0.0; ///< [m]; 0 = 1.5 × spacing
    double backFaceThreshold = 0.25;
    std::uint64_t seed = 1;
    std::uint64_t maxMemory = 0; ///< bytes; 0 = no limit
    /// Finer levels (nimbus/bake/refine.h), 0 to kMaxProbeLevels; −1 = kQualityLevels when the
    /// spacing comes from the quality or a target error is given, else 0 (a spacing given
    /// without a target is a uniform lattice of that spacing).
    int levels = -1;
    double targetError = 0.0;    ///< refine cells whose measured relative error exceeds this; 0 = none (with levels: qualityTargetError)
    std::uint64_t maxProbes = 0; ///< probes over every level at most (refinement stops there); 0 = no limit
    /// Seconds the bake may have spent when refinement adds probes (it stops there, worst
    /// cells refined first); 0 = no limit. The one option whose result depends on the machine.
    double timeBudget = 0.0;
    /// How the file stores the probes' values (lattice::Encoding), or (encodingAuto) the
    /// smallest whose irradiance change at the error points stays within kAutoEncodingMeanChange
    /// and kAutoEncodingP95Change of the bake's own at Float32. The field is rounded to it before the error
    /// estimate, so the report measures what the file holds.
    lattice::Encoding encoding = lattice::Encoding::Float32;
    /// With it, the SH order written (2: L1, the bake's SH truncated; bake::truncatedOrder);
    /// 0 = the bake's. encodingAuto also tries L1 with Q8D8 when the bake's order is above 2.
    int encodingOrder = 0;
    /// With it, the SH layout written (lattice::ShLayout: Zh3 for an order-3 bake with Half or
    /// HalfD8 or Q8D8). encodingAuto also tries ZH3 with Q8D8 when the bake's order is 3.
    lattice::ShLayout encodingLayout = lattice::ShLayout::Full;
    bool encodingAuto = false;
    /// Window the probes whose irradiance rings below zero (bake::dering, representation.h),
    /// before the encoding and the error estimate.
    bool dering = false;
    int errorPoints = 24;        ///< random points for the error estimate (0 = skip)
    std::uint64_t errorSamples = 2048; ///< reference samples per error point
    /// The processes the bake is shared among (nimbus/bake/distribution.h; not owned, may be
    /// null: this process alone). Every rank returns the same field; the options are otherwise
    /// the same on every rank.
    Distribution* distribution = nullptr;
    /// A folder for the radiosity passes' state, written after every pass and resumed from
    /// when the same bake is run again (nimbus/bake/checkpoint.h); empty = none.
    std::filesystem::path checkpoint;
    /// What else a checkpoint must match to be resumed: the caller's name for its code and
    /// inputs (the command line gives its binary's and the scene's hashes).
    std::string checkpointKey;

    /// Fills the quality-derived defaults for a scene with the given bounds and checks every
    /// field (InvalidArgument naming the field otherwise).
    BakeOptions resolved(const scene::Bounds& domain) const;
};

/// encodingAuto's limits on the change an encoding makes to the irradiance the runtime samples
/// (leak-aware, with gradients) at the error points, against Float32: the aim for
/// compact encodings, half a percent on average and 2% at the 95th percentile.
inline constexpr double kAutoEncodingMeanChange = 0.005;
inline constexpr double kAutoEncodingP95Change = 0.02;

struct PassReport {
    int pass = 0;
    double seconds = 0.0;
    std::uint64_t rays = 0;
    double residual = 0.0; ///< relative change of probe irradiance against the previous pass (1 for pass 0)
};

/// One finer level (nimbus/bake/refine.h).
struct LevelReport {
    int level = 0;
    double spacing = 0.0;           ///< [m]
    std::size_t candidates = 0;     ///< cells of the level above whose error was measured
    std::size_t refined = 0;        ///< ... of them refined into this level
    std::size_t probes = 0;         ///< probes of this level (lattice points its cells use)
    std::size_t captures = 0;       ///< new captures (centres and the probes not reused)
    double meanCellError = 0.0;     ///< mean measured error of the candidates (Note [Refinement indicator], refine.cpp)
    double worstCellError = 0.0;
    double worstUnrefinedError = 0.0; ///< the largest error left unrefined (budget), 0 if none
    bool budgetReached = false;     ///< a budget stopped the refinement (`budget` says which)
    /// "probes" (maxProbes), "memory" (maxMemory) or "time" (timeBudget); empty if none.
    std::string budget;
    std::uint64_t rays = 0;
    double seconds = 0.0;
};

struct BakeReport {
    std::size_t latticeProbes = 0;   ///< dims.x · dims.y · dims.z
    std::size_t probes = 0;          ///< allocated and in the lattice (level 0)
    std::size_t skippedProbes = 0;   ///< not allocated (sparse)
    std::size_t invalidProbes = 0;
    std::size_t relocatedProbes = 0;
    std::size_t filledProbes = 0;
    std::uint64_t memoryEstimate = 0; ///< bytes, before the bake
    std::uint64_t memorySaved = 0;    ///< bytes the sparse lattice did not allocate
    std::uint64_t peakMemory = 0;     ///< bytes (process peak resident set)
    std::vector<PassReport> passes;
    std::vector<LevelReport> levels; ///< finer levels, in order (empty for one level)
    /// With gradients and BakeOptions::measuredGradients (Note [Gradient keep], gradients.cpp):
    /// level 0's bricks measured (with a valid point), those that kept their gradients, the
    /// valid points, and their mean error with every brick's gradients, with none and as kept.
    struct GradientKeep {
        bool measured = false;
        std::size_t bricks = 0, kept = 0, points = 0;
        double errorWith = 0.0, errorWithout = 0.0, errorKept = 0.0;
        std::uint64_t rays = 0;
        double seconds = 0.0;
        StageShare share; ///< its captures' share among the ranks (BakeReport::shares lists it too)
    } gradientKeep;
    bool converged = false;
    std::uint64_t rays = 0;
    double seconds = 0.0;
    // Error estimate: irradiance where receivers are (nimbus/bake/error_estimate.h) against the reference.
    std::size_t errorPoints = 0;
    std::uint64_t hitReplayBytes = 0;   ///< the bounce passes' hit replay (at most; 0: not kept)
    std::uint64_t lightCacheBytes = 0;  ///< kept for the bounce passes (at most; 0: not kept)
    double meanRelativeError = 0.0;
    double p95RelativeError = 0.0;
    double referenceStandardError = 0.0; ///< mean relative standard error of the reference itself
    double meanRelativeErrorLeakAware = 0.0; ///< the same with leak-aware sampling
    double p95RelativeErrorLeakAware = 0.0;
    /// The same per group of error points (nimbus/bake/error_estimate.h), worst mean first.
    struct GroupError {
        std::string group; ///< "open", "near surface", "doorway", "under light"
        std::size_t points = 0;
        double mean = 0.0, p95 = 0.0, meanLeakAware = 0.0, p95LeakAware = 0.0;
    };
    std::vector<GroupError> errorGroups;
    /// bakeToTarget's candidates: its bakes, coarsest first, then the cheaper representations
    /// of the first that met the target (`representation` non-empty; empty when the spacing
    /// was given).
    struct Candidate {
        double spacing = 0.0;      ///< level 0's [m]
        int levels = 0;            ///< finer levels allowed
        int order = 0;             ///< SH order
        std::size_t runtimeLights = 0; ///< lights kept as layers (the rest are in the SH)
        std::size_t probes = 0;    ///< over every level
        std::uint64_t bytes = 0;   ///< the field's data arrays, every level's (ProbeField::bytes): what the runtime holds
        double seconds = 0.0;      ///< the candidate's bake, its error estimate included (a representation: its own making and measuring)
        double meanError = 0.0;    ///< leak-aware, at the candidate's own error points (a representation: its bake's)
        double p95Error = 0.0;
        double referenceNoise = 0.0; ///< its reference noise (mean relative standard error)
        /// Empty for a bake; else how the bake above it was turned into this one, without
        /// rays for its light: "order N" (truncated, nimbus/bake/representation.h) or
        /// "lights in SH" (the runtime lights folded into the probes), or both.
        std::string representation;
        bool chosen = false;
    };
    std::vector<Candidate> candidates;
    /// Every encoding measured at the error points (BakeOptions::encoding; all of them with
    /// encodingAuto): the bake's file size in it (bakeToTarget: the bake its search chose,
    /// before a cheaper representation), the change of the sampled irradiance against Float32
    /// (relativeError, floored as the estimate), and the error against the reference; empty
    /// without error points or for a plain Float32 bake.
    struct EncodingTrial {
        int order = 0; ///< the SH order written (the bake's, or 2 for L1)
        lattice::Encoding encoding = lattice::Encoding::Float32;
        lattice::ShLayout layout = lattice::ShLayout::Full;
        std::uint64_t fileBytes = 0;
        double meanChange = 0.0, p95Change = 0.0; ///< leak-aware, against Float32
        double meanError = 0.0, p95Error = 0.0;   ///< leak-aware, against the reference
        double negativeShare = 0.0;               ///< of the points, whose irradiance is negative in some channel
        bool chosen = false;
    };
    std::vector<EncodingTrial> encodings;
    /// With BakeOptions::dering: the probes checked, windowed and skipped (bake::dering).
    std::size_t deringProbes = 0, deringWindowed = 0, deringSkipped = 0;
    double deringLargestLambda = 0.0;
    /// Share of the error points whose irradiance (leak-aware, as written) is negative in some
    /// channel: ringing the encoding or deringing must not add.
    double negativeShare = 0.0;
    /// With a distribution: how many ranks, and each distributed stage's items, seconds per
    /// rank and bytes exchanged, in the order they ran (the first is pass 0).
    int ranks = 1;
    std::vector<StageShare> shares;
    /// With BakeOptions::checkpoint: the bake's checkpoint file, the last pass it resumed
    /// after (−1: it started afresh) and the seconds spent writing checkpoints.
    std::filesystem::path checkpointFile;
    int resumedAfterPass = -1;
    double checkpointSeconds = 0.0;
    BakeOptions options;                 ///< as resolved
};

/// Called from the bake's main thread between chunks of probes: pass, probes done, probes in
/// the pass, last residual.
using Progress = std::function<void(int pass, std::size_t done, std::size_t total, double residual)>;

/// Bytes the bake will need for a lattice of `probes` probes: probe data, per-thread capture
/// buffers and the BVH, and on several ranks (resolved.distribution) the peak of pass 0's
/// exchange. Checked against maxMemory before anything is allocated.
std::uint64_t estimateMemory(std::size_t probes, const BakeOptions& resolved, std::size_t triangles, int threads);

const char* gradientKindName(GradientKind k);
const char* qualityName(Quality q);

} // namespace nimbus::bake
