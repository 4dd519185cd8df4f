// The bake driver: the stages of nimbus/bake/bake.h in order, and the options it resolves.
#include <nimbus/bake/bake.h>
#include <nimbus/bake/checkpoint.h>
#include <nimbus/bake/representation.h>

#include <nimbus/core/error.h>
#include <nimbus/core/format.h>

#include <nlohmann/json.hpp>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <string>

namespace nimbus::bake {

namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); }

std::uint64_t peakResidentBytes() {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmHWM:", 0) == 0) return std::uint64_t(std::stoull(line.substr(6))) * 1024;
    return 0;
}

std::string mib(std::uint64_t bytes) { return std::to_string(bytes / (1024 * 1024)) + " MiB"; }

/// How the field was baked, as the JSON the .nprobe file carries.
std::string bakeParameters(const scene::Scene& sc, const lattice::ProbeField& field, const BakeOptions& o, std::size_t passes) {
    nlohmann::json params;
    params["scene"] = sc.path.string();
    params["order"] = field.order; // the bake's, or the lower one its encoding chose
    params["spacing"] = o.spacing;
    params["cube_res"] = o.cubeRes;
    params["supersample"] = o.supersample;
    params["bounces"] = o.bounces;
    params["tolerance"] = o.tolerance;
    params["gradients"] = gradientKindName(o.gradients);
    params["encoding"] = lattice::encodingLabel(field.encoding, field.shLayout);
    if (o.dering) params["dering"] = "non-negative irradiance";
    if (o.gradients != GradientKind::None) params["gradient_bricks"] = o.measuredGradients ? "measured" : "all";
    params["sparse"] = o.sparse;
    params["seed"] = o.seed;
    params["quality"] = qualityName(o.quality);
    params["passes"] = passes;
    params["levels"] = o.levels;
    params["target_error"] = o.targetError;
    params["max_probes"] = o.maxProbes;
    if (o.timeBudget > 0.0) params["time_budget"] = o.timeBudget;
    if (!field.runtimeLights.empty()) { // their names as the file stores them ("light N" when unnamed)
        nlohmann::json& names = params["runtime_lights"] = nlohmann::json::array();
        for (const lattice::RuntimeLight& l : field.runtimeLights) names.push_back(l.name);
    }
    if (field.hasSky) params["sky_layer"] = true;
    params["units"] = "radiance SH [W sr^-1 m^-2], positions [m], gradients [per m], distances [m]";
    return params.dump();
}

// The longest side of the bake domain [m] (at least 1 mm): what the default and the searched
// spacings divide.
double longestSide(const scene::Bounds& domain) {
    const glm::dvec3 extent = domain.hi - domain.lo;
    return std::max({extent.x, extent.y, extent.z, 1e-3});
}

} // namespace

BakeOptions BakeOptions::resolved(const scene::Bounds& domain) const {
    BakeOptions o = *this;
    // Only the documented sentinels mean "from quality"; every other value out of range is an
    // error naming the field (NaN fails every comparison below).
    if (!(o.spacing >= 0.0) || !std::isfinite(o.spacing))
        throw InvalidArgument("BakeOptions::spacing: expected a finite number > 0 (or 0: from the quality), got " + formatNumber(o.spacing));
    if (o.cubeRes < 0) throw InvalidArgument("BakeOptions::cubeRes: expected 2 to 256 (or 0: from the quality), got " + std::to_string(o.cubeRes));
    if (o.bounces < -1) throw InvalidArgument("BakeOptions::bounces: expected 0 to 1000 (or -1: from the quality), got " + std::to_string(o.bounces));
    if (!(o.tolerance >= 0.0 || o.tolerance == -1.0))
        throw InvalidArgument("BakeOptions::tolerance: expected a number >= 0 (or -1: from the quality), got " + formatNumber(o.tolerance));
    if (o.levels < -1 || o.levels > kMaxProbeLevels)
        throw InvalidArgument("BakeOptions::levels: expected 0 to " + std::to_string(kMaxProbeLevels) + " (or -1: from the quality), got " + std::to_string(o.levels));
    if (!(o.targetError >= 0.0) || !std::isfinite(o.targetError))
        throw InvalidArgument("BakeOptions::targetError: expected a finite relative error > 0 (or 0: no target), got " + formatNumber(o.targetError));
    if (o.errorPoints < 0 || o.errorPoints > 100000)
        throw InvalidArgument("BakeOptions::errorPoints: expected 0 to 100000, got " + std::to_string(o.errorPoints));
    if (o.errorSamples < 1 || o.errorSamples > (1ull << 24))
        throw InvalidArgument("BakeOptions::errorSamples: expected 1 to 16777216, got " + std::to_string(o.errorSamples));
    if (!(o.sparseDistance >= 0.0) || !std::isfinite(o.sparseDistance))
        throw InvalidArgument("BakeOptions::sparseDistance: expected a finite distance >= 0 (or 0: 1.5 spacings)");
    if (!(o.backFaceThreshold >= 0.0 && o.backFaceThreshold <= 1.0))
        throw InvalidArgument("BakeOptions::backFaceThreshold: expected a fraction in [0, 1]");
    const int q = quality == Quality::Draft ? 0 : quality == Quality::Default ? 1 : 2;
    const double longest = longestSide(domain);
    const bool spacingFromQuality = o.spacing <= 0.0;
    if (o.spacing <= 0.0) o.spacing = longest / (q == 0 ? 6.0 : q == 1 ? 12.0 : 24.0);
    if (o.cubeRes <= 0) o.cubeRes = q == 0 ? 8 : q == 1 ? 16 : 32;
    if (o.bounces < 0) o.bounces = q == 0 ? 16 : q == 1 ? 32 : 64;
    if (o.tolerance < 0.0) o.tolerance = q == 0 ? 0.02 : q == 1 ? 0.01 : 0.005;
    if (o.sparseDistance <= 0.0) o.sparseDistance = 1.5 * o.spacing;
    if (o.levels < 0) o.levels = o.targetError > 0.0 || spacingFromQuality ? kQualityLevels : 0;
    if (o.levels > 0 && o.targetError == 0.0) o.targetError = qualityTargetError(o.quality);
    if (!(o.spacing > 0.0) || !std::isfinite(o.spacing)) throw InvalidArgument("BakeOptions::spacing: expected a finite number > 0");
    sh::requireOrder(o.order, kMaxFileOrder, "BakeOptions::order");
    if (o.encodingLayout == lattice::ShLayout::Zh3 && !o.encodingAuto &&
        (o.order != 3 || (o.encodingOrder > 0 && o.encodingOrder != 3) || o.encoding == lattice::Encoding::Float32))
        throw InvalidArgument("BakeOptions::encodingLayout: ZH3 needs an order-3 bake and the f16, f16-d8 or q8-d8 encoding, got order " + std::to_string(o.order) +
                              " with " + lattice::encodingName(o.encoding));
    if (o.cubeRes < 2 || o.cubeRes > 256) throw InvalidArgument("BakeOptions::cubeRes: expected 2 to 256, got " + std::to_string(o.cubeRes));
    if (o.supersample < 1 || o.supersample > 8)
        throw InvalidArgument("BakeOptions::supersample: expected 1 to 8, got " + std::to_string(o.supersample));
    if (o.bounces > 1000) throw InvalidArgument("BakeOptions::bounces: expected 0 to 1000, got " + std::to_string(o.bounces));
    if (o.distribution && o.distribution->size() > 1 && o.timeBudget > 0.0) // each rank's clock would decide alone
        throw InvalidArgument("BakeOptions::timeBudget: not supported on several ranks (its refinement depends on each machine's clock)");
    if (!(o.tolerance >= 0.0)) throw InvalidArgument("BakeOptions::tolerance: expected a number >= 0");
    return o;
}

std::uint64_t estimateMemory(std::size_t probes, const BakeOptions& o, std::size_t triangles, int threads) {
    const std::uint64_t n = std::uint64_t(o.order) * std::uint64_t(o.order);
    // Bake state: delta, current and previous non-delta SH in double (3 × n² × 24 B), the
    // field itself (n² × 12 B SH, 36 B per coefficient of gradients, 192 B of distances,
    // offsets and flags), one working copy for interpolation.
    const std::uint64_t perProbe = 3 * n * 24 + n * 12 * 2 + (o.gradients != GradientKind::None ? n * 36 : 0) + 192 + 16;
    // Per thread: one capture (rays, records, planar RGB, distances: ~80 B per ray).
    const std::uint64_t rays = 6ull * std::uint64_t(o.cubeRes) * std::uint64_t(o.cubeRes) * std::uint64_t(o.supersample * o.supersample);
    const std::uint64_t perThread = rays * 80;
    // Embree BVH and the scene's vertex data: ~150 B per triangle.
    const std::uint64_t base = std::uint64_t(probes) * perProbe + std::uint64_t(std::max(1, threads)) * perThread + std::uint64_t(triangles) * 150;
    if (!o.distribution || o.distribution->size() <= 1) return base;
    // On several ranks, pass 0's exchange holds every probe's record twice at its peak (the
    // gathered buffer and each rank's copy of it, nimbus/bake/distribution.cpp; capture_pass.cpp
    // packs it): flags, offset, distance statistics, the delta and current SH in double, the
    // rays and a sky layer (counted whether the scene has one or not); the runtime lights' 8 B
    // each are left out.
    const std::uint64_t record = 1 + 12 + std::uint64_t(lattice::kDistanceBins) * 8 + n * 48 + 8 + n * 12;
    return base + 2 * std::uint64_t(probes) * record;
}

namespace {

// The report's error fields for `field` at `pts` (both samplers, by group).
void measureError(const lattice::ProbeField& field, const ErrorPoints& pts, BakeReport& report) {
    const bool gradients = field.hasGradients;
    const ErrorEstimate est = estimateError(field, pts, SampleOptions{gradients, false});
    report.errorPoints = pts.points.size();
    report.meanRelativeError = est.mean;
    report.p95RelativeError = est.p95;
    report.referenceStandardError = est.referenceNoise;
    const ErrorEstimate leak = estimateError(field, pts, SampleOptions{gradients, true});
    report.meanRelativeErrorLeakAware = leak.mean;
    report.p95RelativeErrorLeakAware = leak.p95;
    report.errorGroups.clear();
    for (const GroupError& g : est.groups) {
        BakeReport::GroupError r{errorGroupName(g.group), g.points, g.mean, g.p95, 0.0, 0.0};
        for (const GroupError& l : leak.groups)
            if (l.group == g.group) r.meanLeakAware = l.mean, r.p95LeakAware = l.p95;
        report.errorGroups.push_back(r);
    }
}

// The share of `pts` where `field`'s irradiance (leak-aware, as the runtime samples) is
// negative in some channel.
double negativeShare(const lattice::ProbeField& field, const ErrorPoints& pts) {
    std::size_t negative = 0;
    for (std::size_t k = 0; k < pts.points.size(); ++k) {
        const glm::dvec3 e = sampleIrradiance(field, pts.points[k], pts.normals[k], SampleOptions{field.hasGradients, true});
        negative += e.x < 0.0 || e.y < 0.0 || e.z < 0.0;
    }
    return pts.points.empty() ? 0.0 : double(negative) / double(pts.points.size());
}

// The storage encoding (BakeOptions::encoding, encodingOrder, encodingAuto): each candidate
// (its SH order and encoding) made as its file will hold it and measured at the error points
// — the change of the irradiance the runtime samples against the bake's own at float32, and
// the error against the reference — and the field made the one chosen. A plain float32 bake
// costs nothing; without points, auto keeps float32 at the bake's order. `parameters` gives a
// field's bake-parameter text, so that each trial's file size is its file's.
template <class Parameters>
void encodeField(lattice::ProbeField& field, const ErrorPoints* pts, const BakeOptions& o, BakeReport& report, Parameters&& parameters) {
    using lattice::Encoding;
    using lattice::ShLayout;
    struct Trial {
        int order;
        Encoding encoding;
        ShLayout layout = ShLayout::Full;
        bool operator==(const Trial&) const = default;
    };
    const int bakeOrder = field.order;
    const int fixedOrder = o.encodingOrder > 0 ? std::min(o.encodingOrder, bakeOrder) : bakeOrder;
    if (!o.encodingAuto && o.encoding == Encoding::Float32 && fixedOrder == bakeOrder && o.encodingLayout == ShLayout::Full) return;
    Trial chosen = o.encodingAuto ? Trial{bakeOrder, Encoding::Float32} : Trial{fixedOrder, o.encoding, o.encodingLayout};
    if (pts && !pts->points.empty()) {
        const SampleOptions sampling{field.hasGradients, true};
        ErrorPoints exact = *pts; // the bake's own float32 irradiance as the reference of the change
        for (std::size_t k = 0; k < exact.points.size(); ++k) exact.reference[k] = sampleIrradiance(field, pts->points[k], pts->normals[k], sampling);
        std::vector<Trial> trials{{bakeOrder, Encoding::Float32}};
        if (o.encodingAuto) {
            trials.insert(trials.end(), {{bakeOrder, Encoding::Half}, {bakeOrder, Encoding::HalfD8}, {bakeOrder, Encoding::Q8D8}});
            if (bakeOrder == 3) trials.push_back({3, Encoding::Q8D8, ShLayout::Zh3}); // L1 and a zonal L2 lobe
            if (bakeOrder > 2) trials.push_back({2, Encoding::Q8D8}); // L1: the layout engines store most
        } else {
            trials.push_back(chosen);
        }
        std::uint64_t smallest = std::numeric_limits<std::uint64_t>::max();
        std::optional<lattice::ProbeField> chosenField; // the trial chosen, kept rather than made again
        for (const Trial& trial : trials) {
            lattice::ProbeField f = trial.order == bakeOrder ? field : truncatedOrder(field, trial.order);
            f.encoding = trial.encoding;
            f.shLayout = trial.layout;
            lattice::applyEncoding(f);
            BakeReport::EncodingTrial t;
            t.order = trial.order;
            t.encoding = trial.encoding;
            t.layout = trial.layout;
            f.bakeParameters = parameters(f);
            t.fileBytes = lattice::serializeProbeFile(f).size();
            const ErrorEstimate change = estimateError(f, exact, sampling), error = estimateError(f, *pts, sampling);
            t.meanChange = change.mean;
            t.p95Change = change.p95;
            t.meanError = error.mean;
            t.p95Error = error.p95;
            t.negativeShare = negativeShare(f, *pts);
            if (o.encodingAuto && t.meanChange <= kAutoEncodingMeanChange && t.p95Change <= kAutoEncodingP95Change && t.fileBytes < smallest) {
                smallest = t.fileBytes;
                chosen = trial;
            }
            if (trial == chosen) chosenField = std::move(f);
            report.encodings.push_back(t);
        }
        for (BakeReport::EncodingTrial& t : report.encodings) t.chosen = Trial{t.order, t.encoding, t.layout} == chosen;
        field = std::move(*chosenField); // the chosen trial is always among the trials
        return;
    }
    if (chosen.order != bakeOrder) field = truncatedOrder(field, chosen.order);
    field.encoding = chosen.encoding;
    field.shLayout = chosen.layout;
    lattice::applyEncoding(field);
}

// bake(), also handing back its error points (when `points` is not null and it has some).
lattice::ProbeField bakeKeepingPoints(const scene::RayTracer& tracer, const BakeOptions& options, BakeReport& report, const Progress& progress,
                                      ErrorPoints* points) {
    const auto start = Clock::now();
    const scene::Scene& sc = tracer.scene();
    const scene::Bounds domain = bakeDomain(sc);
    const BakeOptions o = options.resolved(domain);
    report = BakeReport{};
    report.options = o;

    // 1–2. Where the probes go, and whether the bake fits in memory.
    lattice::ProbeField field;
    field.order = o.order;
    field.hasGradients = o.gradients != GradientKind::None;
    field.hasDistances = true;
    field.runtimeLights = runtimeLights(sc);
    // Note [Shadow edges] (lattice/runtime_light.h): for the lights with a hard shadow.
    field.hasEdgeDistances = std::any_of(field.runtimeLights.begin(), field.runtimeLights.end(),
                                         [](const lattice::RuntimeLight& l) { return lattice::hasShadowEdge(l.type); });
    field.hasSky = sc.environment.layer && sc.environment.type != scene::EnvironmentType::None;
    field.layout = planLattice(domain, o);
    // The most probes that fit in BakeOptions::maxMemory (the estimate is linear in probes).
    const int threads = tbb::this_task_arena::max_concurrency();
    const std::uint64_t fixed = estimateMemory(0, o, sc.triangleCount(), threads);
    const std::uint64_t perProbe = estimateMemory(1, o, 0, 0) - estimateMemory(0, o, 0, 0);
    const std::size_t maxProbes = o.maxMemory == 0 ? std::numeric_limits<std::size_t>::max()
                                  : o.maxMemory < fixed ? 0
                                                        : std::size_t((o.maxMemory - fixed) / perProbe);
    auto refuse = [&](const std::string& need) {
        throw Error("the bake needs " + need + ", above BakeOptions::maxMemory " + mib(o.maxMemory) + (o.sparse ? ": use a larger spacing or a lower order" : ": use a larger spacing, a sparse lattice or a lower order"));
    };
    const BrickAllocation allocation = allocateBricks(tracer, field.layout, o, maxProbes);
    if (allocation.overBudget)
        refuse(allocation.estimated ? "at least " + std::to_string(allocation.estimate) + " probes (estimated from a sample of the sparse lattice's bricks)"
                                    : "more than " + std::to_string(maxProbes) + " probes (counted while allocating the sparse lattice)");
    const std::vector<glm::ivec3>& bricks = allocation.bricks;
    report.latticeProbes = std::size_t(field.layout.dims.x) * std::size_t(field.layout.dims.y) * std::size_t(field.layout.dims.z);
    report.probes = countProbes(field.layout, bricks);
    report.skippedProbes = report.latticeProbes - report.probes;
    report.memoryEstimate = estimateMemory(report.probes, o, sc.triangleCount(), threads);
    report.memorySaved = estimateMemory(report.latticeProbes, o, 0, 0) - estimateMemory(report.probes, o, 0, 0);
    if (o.maxMemory > 0 && report.memoryEstimate > o.maxMemory) refuse("about " + mib(report.memoryEstimate) + " (" + std::to_string(report.probes) + " probes)");
    field.allocate(bricks);

    // 3–4. Capture passes: direct light, then bounces until converged.
    CaptureContext ctx(tracer, o, field, progress);
    RadiosityState state(field);
    // The bounce passes' hits are replayed (Note [Hit replay], capture_pass.cpp) when the
    // record fits beside the bake in BakeOptions::maxMemory (without one, in
    // kDefaultHitReplayBytes); else the lights' irradiance at the hits is kept when that fits.
    const std::uint64_t replayBytes = hitReplayBytes(report.probes, o), cacheBytes = lightCacheBytes(report.probes, o);
    const std::uint64_t room = o.maxMemory == 0 ? kDefaultHitReplayBytes : o.maxMemory - std::min(o.maxMemory, report.memoryEstimate);
    const bool cacheable = o.cacheBounceLights && o.bounces >= 2; // a pass after the first bounce reads it
    state.replayHits = cacheable && replayBytes <= room;
    state.cacheLights = cacheable && !state.replayHits && (o.maxMemory == 0 || cacheBytes <= room);
    report.hitReplayBytes = state.replayHits ? replayBytes : 0;
    report.lightCacheBytes = state.cacheLights ? cacheBytes : 0;
    // With a checkpoint (nimbus/bake/checkpoint.h), the passes a killed run completed are
    // read back instead of captured again, and each pass's state is written after it.
    const std::string checkpointKeyText = o.checkpoint.empty() ? std::string() : checkpointKey(o, field);
    std::optional<CheckpointStages> stages;
    if (!o.checkpoint.empty()) {
        if (o.timeBudget == 0.0) { // a time budget's refinement depends on the clock: its stages are not kept
            stages.emplace(o.checkpoint, stageKey(o, checkpointKeyText), o.distribution);
            ctx.stages = &*stages;
        }
        report.checkpointFile = checkpointPath(o.checkpoint, checkpointKeyText);
        CheckpointProgress resumed;
        if (loadCheckpoint(ctx, report.checkpointFile, checkpointKeyText, field, state, resumed)) {
            report.passes = std::move(resumed.passes);
            report.converged = resumed.converged;
            report.resumedAfterPass = report.passes.back().pass;
        }
    }
    double residual = report.passes.empty() ? 1.0 : report.passes.back().residual;
    for (int pass = int(report.passes.size()); pass <= o.bounces && !report.converged; ++pass) {
        const PassReport pr = capturePass(ctx, pass, residual, field, state);
        report.passes.push_back(pr);
        report.rays += pr.rays;
        const double previous = residual;
        residual = pr.residual;
        report.converged = pass >= 1 && residual < o.tolerance && (pass == 1 || remainingChange(residual, previous) < o.tolerance);
        if (!o.checkpoint.empty()) {
            const auto writeStart = Clock::now();
            saveCheckpoint(ctx, report.checkpointFile, checkpointKeyText, field, state, CheckpointProgress{report.passes, report.converged});
            report.checkpointSeconds += seconds(writeStart);
        }
    }

    report.ranks = o.distribution ? o.distribution->size() : 1;
    report.shares = std::move(state.shares);
    state.replay = {}; // what follows gathers from state.gather alone
    state.lightCache = {};

    // 5. The output SH, then invalid probes filled from their neighbours.
    composeProbes(ctx, state, field);
    for (std::size_t i : ctx.probes) {
        if (!(field.flags[i] & lattice::kProbeValid)) ++report.invalidProbes;
        if (field.flags[i] & lattice::kProbeRelocated) ++report.relocatedProbes;
    }
    report.filledProbes = dilate(field, ctx.probes);

    // 6. Gradients, only when asked, and kept only where they help (Note [Gradient keep]).
    if (o.gradients == GradientKind::Lattice) {
        latticeGradients(field, ctx.probes);
    } else if (o.gradients == GradientKind::Capture) {
        StageShare share;
        const PassReport pr = captureGradients(ctx, bounceRadiance(tracer, state.gather, o.seed), int(report.passes.size()), residual, field, &share);
        if (report.ranks > 1) report.shares.push_back(std::move(share));
        report.passes.push_back(pr);
        report.rays += pr.rays;
    }
    if (field.hasGradients && o.measuredGradients) { // only in the bricks where they help
        const auto keepStart = Clock::now();
        report.gradientKeep = keepGradientsWhereTheyHelp(ctx, state.gather, field);
        report.gradientKeep.seconds = seconds(keepStart);
        if (report.ranks > 1) report.shares.push_back(report.gradientKeep.share);
        report.rays += report.gradientKeep.rays;
    }

    // 7. Finer levels where the lattice interpolates worse than the target.
    if (o.levels > 0) refineLevels(ctx, state, field, report, seconds(start));

    // 8. The error against the reference where receivers are (open, near surfaces, doorways, lights).
    //    The field is first deringed and rounded to its storage encoding, so this measures what
    //    is written.
    auto parameters = [&](const lattice::ProbeField& f) { return bakeParameters(sc, f, o, report.passes.size()); };
    if (o.dering) {
        const DeringReport d = dering(field);
        report.deringProbes = d.probes;
        report.deringWindowed = d.windowed;
        report.deringSkipped = d.skipped;
        report.deringLargestLambda = d.largestLambda;
    }
    if (o.errorPoints > 0) {
        ErrorPoints pts = makeErrorPoints(tracer, field, o.errorPoints, o.errorSamples, o.seed, o.distribution, ctx.stages);
        encodeField(field, &pts, o, report, parameters);
        measureError(field, pts, report);
        report.negativeShare = negativeShare(field, pts);
        if (points) *points = std::move(pts);
    } else {
        encodeField(field, nullptr, o, report, parameters);
    }

    field.bakeParameters = parameters(field);
    report.options.order = field.order;
    report.seconds = seconds(start);
    report.peakMemory = peakResidentBytes();
    return field;
}

} // namespace

lattice::ProbeField bake(const scene::RayTracer& tracer, const BakeOptions& options, BakeReport& report, const Progress& progress) {
    return bakeKeepingPoints(tracer, options, report, progress, nullptr);
}

namespace {

BakeReport::Candidate candidateOf(const lattice::ProbeField& f, const BakeReport& r) {
    BakeReport::Candidate c;
    c.spacing = r.options.spacing;
    c.levels = r.options.levels;
    c.order = f.order;
    c.runtimeLights = f.runtimeLights.size();
    c.probes = r.probes;
    for (const LevelReport& l : r.levels) c.probes += l.probes;
    c.bytes = f.bytes();
    c.meanError = r.meanRelativeErrorLeakAware;
    c.p95Error = r.p95RelativeErrorLeakAware;
    c.referenceNoise = r.referenceStandardError;
    return c;
}

// The bake parameters of a representation: the bake's, with its order, what remains of its
// runtime lights, and how it was made.
std::string representationParameters(const lattice::ProbeField& f, const std::string& bakeParameters, const std::string& representation) {
    nlohmann::json params = nlohmann::json::parse(bakeParameters);
    params["order"] = f.order;
    if (f.runtimeLights.empty()) params.erase("runtime_lights");
    params["representation"] = representation;
    return params.dump();
}

} // namespace

lattice::ProbeField bakeToTarget(const scene::RayTracer& tracer, const BakeOptions& options, BakeReport& report, const Progress& progress) {
    if (!(options.targetError > 0.0) || options.spacing != 0.0) return bake(tracer, options, report, progress);
    const scene::Bounds domain = bakeDomain(tracer.scene());
    (void)options.resolved(domain); // every option checked before the first candidate
    const double longest = longestSide(domain);
    std::vector<BakeReport::Candidate> tried;
    lattice::ProbeField best;
    BakeReport bestReport;
    ErrorPoints bestPoints;
    std::size_t bestIndex = 0;
    for (const double division : kSearchDivisions) {
        BakeOptions candidate = options;
        candidate.spacing = longest / division;
        candidate.errorPoints = std::max(options.errorPoints, kSearchErrorPoints);
        if (candidate.levels < 0) candidate.levels = 2;
        const auto start = Clock::now();
        BakeReport r;
        ErrorPoints pts;
        lattice::ProbeField f;
        try {
            f = bakeKeepingPoints(tracer, candidate, r, progress, &pts);
        } catch (const InvalidArgument&) {
            throw;
        } catch (const InternalError&) {
            throw;
        } catch (const Error&) { // the only other: above maxMemory. Finer would not fit either.
            if (tried.empty()) throw;
            break;
        }
        if (!tried.empty() && options.maxProbes > 0 && r.probes > options.maxProbes) break; // finer would not fit either
        BakeReport::Candidate c = candidateOf(f, r);
        c.seconds = seconds(start);
        const bool better = tried.empty() || c.meanError < bestReport.meanRelativeErrorLeakAware;
        tried.push_back(c);
        if (better) {
            best = std::move(f);
            bestReport = std::move(r);
            bestPoints = std::move(pts);
            bestIndex = tried.size() - 1;
        }
        if (c.meanError <= options.targetError) break; // the coarsest that meets it: the fewest probes
    }

    // Note [Cheaper representations]: the bake that met the target, at a lower order and with
    // its runtime lights in the SH, measured at its own error points; the fewest bytes that
    // still meet the target is kept.
    if (bestReport.meanRelativeErrorLeakAware <= options.targetError && !bestPoints.points.empty()) {
        struct Trial { int order; bool fold; };
        std::vector<Trial> trials;
        for (int order = best.order - 1; order >= kSearchLeastOrder; --order) trials.push_back({order, false});
        if (!best.runtimeLights.empty())
            for (int order = best.order; order >= kSearchLeastOrder; --order) trials.push_back({order, true});
        const lattice::ProbeField folded = best.runtimeLights.empty() ? lattice::ProbeField{} : lightsInSH(tracer, best, options.seed);
        std::optional<lattice::ProbeField> cheaper;
        BakeReport cheaperReport;
        for (const Trial& t : trials) {
            const auto start = Clock::now();
            const lattice::ProbeField& base = t.fold ? folded : best;
            lattice::ProbeField f = t.order == base.order ? base : truncatedOrder(base, t.order);
            lattice::applyEncoding(f); // as its file would hold it (the bake's encoding, which it keeps)
            std::string what = t.order != best.order ? "order " + std::to_string(t.order) : "";
            if (t.fold) what += std::string(what.empty() ? "" : ", ") + "lights in SH";
            BakeReport r = bestReport;
            measureError(f, bestPoints, r);
            BakeReport::Candidate c = candidateOf(f, r);
            c.seconds = seconds(start);
            c.representation = what;
            tried.push_back(c);
            if (c.meanError <= options.targetError && c.p95Error <= kSearchTailRatio * options.targetError && c.bytes < tried[bestIndex].bytes) {
                f.bakeParameters = representationParameters(f, best.bakeParameters, what);
                r.options.order = f.order;
                cheaper = std::move(f);
                cheaperReport = std::move(r);
                bestIndex = tried.size() - 1;
            }
        }
        if (cheaper) {
            best = std::move(*cheaper);
            bestReport = std::move(cheaperReport);
        }
    }
    for (std::size_t k = 0; k < tried.size(); ++k) tried[k].chosen = k == bestIndex;
    report = std::move(bestReport);
    report.candidates = std::move(tried);
    return best;
}

const char* gradientKindName(GradientKind k) {
    constexpr const char* kNames[] = {"none", "lattice", "capture"};
    return kNames[int(k)];
}

const char* qualityName(Quality q) {
    constexpr const char* kNames[] = {"draft", "default", "high"};
    return kNames[int(q)];
}

} // namespace nimbus::bake
