// `nimbus bake SCENE -o OUT.nprobe [--spacing S] [--order N] [--cube-res R] [--bounces K]
//  [--tolerance T] [--gradients none|lattice|capture] [--gradient-bricks measured|all] [--sparse] [--threads N] [--seed N]
//  [--max-memory SIZE] [--quality draft|default|high] [--levels N] [--target-error E]
//  [--max-probes N] [--time-budget S] [--require-target] [--checkpoint DIR] [--vdb F] [--vtk F] [--report F.json]`
#include "commands.h"
#include "memory_size.h"
#include "mpi_session.h"

#include <nimbus/bake/bake.h>
#include <nimbus/core/atomic_file.h>
#include <nimbus/core/checksum.h>
#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/export/export.h>
#include <nimbus/lattice/probe_file_writer.h>
#include <nimbus/scene/ray_tracer.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <new>
#include <optional>
#include <unistd.h>

namespace nimbus::tools {

namespace {

struct BakeArgs {
    std::string scene, output, vdb, vtk, report, gradients = "lattice", gradientBricks = "measured", quality = "default", maxMemory;
    std::string checkpoint; ///< folder of the passes' checkpoints (nimbus/bake/checkpoint.h)
    // Unset means "from --quality"; a value given must be in its documented range.
    std::optional<double> spacing, tolerance, targetError;
    std::optional<int> cubeRes, bounces, levels;
    std::uint64_t maxProbes = 0;
    std::optional<double> timeBudget;
    bool requireTarget = false;
    int order = 3, threads = 0, supersample = 1, errorPoints = 24;
    std::uint64_t seed = 1;
    bool sparse = false;
    bool gradientStudy = false;
    std::string encoding = "f32";
    bool dering = false;
};

// The flag of the budget that stopped a level's refinement (LevelReport::budget).
std::string budgetFlag(const std::string& budget) {
    return budget == "memory" ? "--max-memory" : budget == "time" ? "--time-budget" : "--max-probes";
}

std::string mib(std::uint64_t bytes) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f MiB", double(bytes) / (1024.0 * 1024.0));
    return buf;
}

// What --encoding calls an order, encoding and SH layout: "f16-d8", "zh3-q8-d8", or
// "l1-q8-d8" below the bake's order (the first trial's, when there are trials; else the
// order the options asked for).
std::string encodingLabel(int order, lattice::Encoding e, lattice::ShLayout layout, const bake::BakeReport& r) {
    const bool lower = r.encodings.empty() ? r.options.encodingOrder == 2 && order == 2 : order < r.encodings.front().order;
    return lower ? "l" + std::to_string(order - 1) + "-" + lattice::encodingName(e) : lattice::encodingLabel(e, layout);
}

nlohmann::json reportJson(const bake::BakeReport& r, const lattice::ProbeField& f, const BakeArgs& a) {
    nlohmann::json j;
    j["scene"] = a.scene;
    j["output"] = a.output;
    j["options"] = nlohmann::json::parse(f.bakeParameters);
    j["lattice"] = {{"dims", {f.layout.dims.x, f.layout.dims.y, f.layout.dims.z}},
                    {"origin", {f.layout.origin.x, f.layout.origin.y, f.layout.origin.z}},
                    {"spacing", f.layout.spacing},
                    {"bricks", f.bricks.size()}};
    j["probes"] = {{"lattice", r.latticeProbes}, {"baked", r.probes}, {"skipped", r.skippedProbes},
                   {"invalid", r.invalidProbes}, {"relocated", r.relocatedProbes}, {"filled", r.filledProbes}};
    j["memory"] = {{"estimate_bytes", r.memoryEstimate}, {"saved_bytes", r.memorySaved}, {"peak_bytes", r.peakMemory},
                   {"field_bytes", f.bytes()}};
    j["passes"] = nlohmann::json::array();
    for (const auto& p : r.passes)
        j["passes"].push_back({{"pass", p.pass}, {"seconds", p.seconds}, {"rays", p.rays}, {"residual", p.residual}});
    j["levels"] = nlohmann::json::array();
    for (const auto& l : r.levels)
        j["levels"].push_back({{"level", l.level}, {"spacing", l.spacing}, {"candidates", l.candidates}, {"refined", l.refined},
                               {"probes", l.probes}, {"captures", l.captures}, {"mean_cell_error", l.meanCellError},
                               {"worst_cell_error", l.worstCellError}, {"worst_unrefined_error", l.worstUnrefinedError},
                               {"budget_reached", l.budgetReached}, {"budget", l.budget}, {"rays", l.rays}, {"seconds", l.seconds}});
    if (r.gradientKeep.measured)
        j["gradient_bricks"] = {{"measured", r.gradientKeep.bricks}, {"kept", r.gradientKeep.kept}, {"points", r.gradientKeep.points},
                                {"error_with", r.gradientKeep.errorWith}, {"error_without", r.gradientKeep.errorWithout},
                                {"error_kept", r.gradientKeep.errorKept}, {"rays", r.gradientKeep.rays}, {"seconds", r.gradientKeep.seconds}};
    if (!r.candidates.empty()) {
        nlohmann::json& search = j["target_search"] = nlohmann::json::array();
        for (const auto& c : r.candidates)
            search.push_back({{"spacing", c.spacing}, {"levels", c.levels}, {"order", c.order}, {"runtime_lights", c.runtimeLights},
                              {"representation", c.representation.empty() ? "bake" : c.representation}, {"probes", c.probes},
                              {"bytes", c.bytes}, {"seconds", c.seconds},
                              {"mean_relative_error", c.meanError}, {"p95_relative_error", c.p95Error},
                              {"reference_relative_standard_error", c.referenceNoise}, {"chosen", c.chosen}});
    }
    j["encoding"] = {{"chosen", encodingLabel(f.order, f.encoding, f.shLayout, r)}, {"trials", nlohmann::json::array()},
                     {"measure", "leak-aware irradiance at the error points: its change against f32, its error against the reference"}};
    if (r.options.dering)
        j["dering"] = {{"probes", r.deringProbes}, {"windowed", r.deringWindowed}, {"skipped", r.deringSkipped},
                       {"largest_lambda", r.deringLargestLambda}};
    for (const auto& t : r.encodings)
        j["encoding"]["trials"].push_back({{"encoding", encodingLabel(t.order, t.encoding, t.layout, r)}, {"order", t.order}, {"file_bytes", t.fileBytes},
                                          {"mean_change", t.meanChange}, {"p95_change", t.p95Change},
                                          {"mean_relative_error", t.meanError}, {"p95_relative_error", t.p95Error},
                                          {"negative_share", t.negativeShare}, {"chosen", t.chosen}});
    if (r.options.targetError > 0.0)
        j["target"] = {{"error", r.options.targetError}, {"reached", r.errorPoints == 0 || r.meanRelativeErrorLeakAware <= r.options.targetError},
                       {"measure", "leak-aware mean relative error at the error points"}};
    // Per rank, its probes and seconds in each pass (one rank: the whole bake's), then every
    // distributed stage; and the bytes each stage's exchange moved (docs/distributed.md).
    j["ranks"] = nlohmann::json::array();
    j["exchanges"] = nlohmann::json::array();
    const bool passesShared = std::any_of(r.shares.begin(), r.shares.end(), [](const bake::StageShare& sh) { return sh.stage.rfind("pass ", 0) == 0; });
    for (int rank = 0; rank < r.ranks; ++rank) {
        nlohmann::json e = {{"rank", rank}, {"pass_probes", nlohmann::json::array()}, {"pass_seconds", nlohmann::json::array()},
                            {"stages", nlohmann::json::array()}};
        if (!passesShared)
            for (const auto& p : r.passes) e["pass_probes"].push_back(r.probes), e["pass_seconds"].push_back(p.seconds);
        for (const auto& sh : r.shares) {
            const std::size_t k = std::size_t(rank);
            if (sh.stage.rfind("pass ", 0) == 0) e["pass_probes"].push_back(sh.items[k]), e["pass_seconds"].push_back(sh.seconds[k]);
            e["stages"].push_back({{"stage", sh.stage}, {"items", sh.items[k]}, {"seconds", sh.seconds[k]}});
        }
        j["ranks"].push_back(e);
    }
    for (const auto& sh : r.shares) j["exchanges"].push_back({{"stage", sh.stage}, {"bytes", sh.bytes}});
    if (!r.checkpointFile.empty())
        j["checkpoint"] = {{"file", r.checkpointFile.string()}, {"resumed_after_pass", r.resumedAfterPass}, {"write_seconds", r.checkpointSeconds}};
    j["converged"] = r.converged;
    j["hit_replay_bytes"] = r.hitReplayBytes;
    j["light_cache_bytes"] = r.lightCacheBytes;
    j["rays"] = r.rays;
    j["seconds"] = r.seconds;
    j["error_estimate"] = {{"points", r.errorPoints}, {"mean_relative_error", r.meanRelativeError},
                           {"p95_relative_error", r.p95RelativeError}, {"reference_relative_standard_error", r.referenceStandardError},
                           {"leak_aware_mean_relative_error", r.meanRelativeErrorLeakAware},
                           {"leak_aware_p95_relative_error", r.p95RelativeErrorLeakAware},
                           {"negative_share", r.negativeShare},
                           {"measure", "irradiance at points where receivers are (open space, 2-30 cm from surfaces, doorways, "
                                       "under lights) against the reference path tracer"}};
    j["error_estimate"]["groups"] = nlohmann::json::array();
    for (const auto& g : r.errorGroups)
        j["error_estimate"]["groups"].push_back({{"group", g.group}, {"points", g.points}, {"mean_relative_error", g.mean},
                                                 {"p95_relative_error", g.p95}, {"leak_aware_mean_relative_error", g.meanLeakAware},
                                                 {"leak_aware_p95_relative_error", g.p95LeakAware}});
    return j;
}

// The scene as loaded: its file and every mesh, material and environment texel it holds.
std::string sceneHash(const scene::Scene& s) {
    std::uint64_t h = kFnv1a64Basis;
    auto mix = [&](const void* p, std::size_t n) { h = fnv1a64(static_cast<const std::uint8_t*>(p), n, h); };
    if (std::ifstream in{s.path, std::ios::binary}) {
        const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
        mix(text.data(), text.size());
    }
    for (const scene::Mesh& m : s.meshes) {
        mix(m.positions.data(), m.positions.size() * sizeof(m.positions[0]));
        mix(m.triangles.data(), m.triangles.size() * sizeof(m.triangles[0]));
        mix(m.materials.data(), m.materials.size() * sizeof(m.materials[0]));
    }
    for (const scene::Material& m : s.materials) mix(&m.albedo, sizeof(m.albedo)), mix(&m.emission, sizeof(m.emission));
    if (s.environment.image) {
        const auto& px = s.environment.image->rgb;
        mix(px.data(), px.size() * sizeof(px[0]));
    }
    return hashText(h);
}

// What every rank of a distributed bake must share: its command line, its binary and the scene.
std::string runFingerprint(const scene::Scene& s) { return "command line: " + commandLine() + "; binary " + binaryHash() + "; scene " + sceneHash(s); }

// What a bake says when a signal ends it: mpirun's SIGTERM to the ranks left when one has
// died, a scheduler's at the end of its time slot, Ctrl-C. Written from the handler (write(2)
// alone), then the signal's default action ends the process as it would have.
std::string gStopMessage;
extern "C" void stopOnSignal(int sig) {
    if (!gStopMessage.empty()) {
        const ssize_t written = ::write(STDERR_FILENO, gStopMessage.data(), gStopMessage.size());
        (void)written;
    }
    std::signal(sig, SIG_DFL);
    std::raise(sig);
}
void sayWhyOnSignal(const BakeArgs& a) {
    gStopMessage = "\nnimbus: error: bake " + a.scene + ": stopped by a signal (" +
                   (distribution() ? "another rank ended or the job was cancelled" : "the process was interrupted or cancelled") + "); " + a.output +
                   " and the other outputs were not written" +
                   (a.checkpoint.empty() ? std::string(": the bake starts afresh when run again (--checkpoint DIR keeps its passes)\n")
                                         : ": the same command resumes from the last pass in " + a.checkpoint + "\n");
    for (const int sig : {SIGTERM, SIGINT, SIGHUP}) std::signal(sig, stopOnSignal);
}
void quietOnSignal() {
    for (const int sig : {SIGTERM, SIGINT, SIGHUP}) std::signal(sig, SIG_DFL);
}

// The --checkpoint folder, made now (rank 0) so that a path that cannot hold it fails before
// any work.
void prepareCheckpointFolder(const std::filesystem::path& dir) {
    std::error_code ec;
    if (std::filesystem::exists(dir, ec) && !std::filesystem::is_directory(dir, ec))
        throw FileError(dir.string() + ": --checkpoint: expected a folder, got a file");
    std::filesystem::create_directories(dir, ec);
    if (ec) throw FileError(dir.string() + ": --checkpoint: the folder could not be created: " + ec.message());
    if (::access(dir.c_str(), W_OK) != 0) throw FileError(dir.string() + ": --checkpoint: the folder is not writable");
}

void runBake(const BakeArgs& a) {
    const bool root = processRank() == 0; // rank 0 alone writes and prints (docs/distributed.md)
    // Everything that can fail on one rank alone — its arguments, its outputs' folders, its
    // copy of the scene — happens before the first exchange, and the ranks then compare
    // their results and what they were started with (mpi_session.h): one message, no hang.
    bake::BakeOptions o;
    AtomicOutputSet outputs;
    std::filesystem::path probeOut, vdbOut, vtkOut, reportOut;
    std::optional<scene::Scene> loaded;
    std::string startError;
    try {
        if (a.spacing && !(*a.spacing > 0.0 && std::isfinite(*a.spacing)))
            throw InvalidArgument("--spacing: expected a finite number of metres > 0, got " + formatNumber(*a.spacing));
        if (a.cubeRes && (*a.cubeRes < 2 || *a.cubeRes > 256)) throw InvalidArgument("--cube-res: expected 2 to 256, got " + std::to_string(*a.cubeRes));
        if (a.bounces && (*a.bounces < 0 || *a.bounces > 1000)) throw InvalidArgument("--bounces: expected 0 to 1000, got " + std::to_string(*a.bounces));
        if (a.tolerance && !(*a.tolerance >= 0.0 && *a.tolerance < 1.0))
            throw InvalidArgument("--tolerance: expected a relative change in [0, 1), got " + formatNumber(*a.tolerance));
        if (a.errorPoints < 0 || a.errorPoints > 100000) throw InvalidArgument("--error-points: expected 0 to 100000, got " + std::to_string(a.errorPoints));
        if (a.targetError && !(*a.targetError > 0.0 && *a.targetError < 10.0))
            throw InvalidArgument("--target-error: expected a relative error > 0 and below 10 (0.1 = 10%), got " + formatNumber(*a.targetError));
        if (a.levels && (*a.levels < 0 || *a.levels > kMaxProbeLevels))
            throw InvalidArgument("--levels: expected 0 to " + std::to_string(kMaxProbeLevels) + ", got " + std::to_string(*a.levels));
        if (a.requireTarget && !a.targetError && !(a.levels && *a.levels > 0)) throw InvalidArgument("--require-target: needs --target-error or --levels");
        if (a.timeBudget && !(*a.timeBudget > 0.0 && *a.timeBudget <= 1e7))
            throw InvalidArgument("--time-budget: expected seconds > 0 (at most 1e7), got " + formatNumber(*a.timeBudget));
        o.spacing = a.spacing.value_or(0.0);
        o.order = a.order;
        o.cubeRes = a.cubeRes.value_or(0);
        o.bounces = a.bounces.value_or(-1);
        o.tolerance = a.tolerance.value_or(-1.0);
        o.sparse = a.sparse;
        o.seed = a.seed;
        o.supersample = a.supersample;
        o.errorPoints = a.errorPoints;
        o.levels = a.levels.value_or(-1);
        o.targetError = a.targetError.value_or(0.0);
        o.maxProbes = a.maxProbes;
        o.timeBudget = a.timeBudget.value_or(0.0);
        o.maxMemory = parseSize(a.maxMemory);
        o.encodingAuto = a.encoding == "auto";
        o.dering = a.dering;
        const bool l1 = a.encoding.rfind("l1-", 0) == 0;   // L1: the SH truncated to order 2
        const bool zh3 = a.encoding.rfind("zh3-", 0) == 0; // L1 and a zonal L2 lobe (lattice::ShLayout)
        const std::string storage = l1 ? a.encoding.substr(3) : zh3 ? a.encoding.substr(4) : a.encoding;
        o.encodingOrder = l1 ? 2 : 0;
        o.encodingLayout = zh3 ? lattice::ShLayout::Zh3 : lattice::ShLayout::Full;
        o.encoding = storage == "f16"      ? lattice::Encoding::Half
                     : storage == "f16-d8" ? lattice::Encoding::HalfD8
                     : storage == "q8-d8"  ? lattice::Encoding::Q8D8
                                           : lattice::Encoding::Float32;
        o.gradients = a.gradients == "lattice" ? bake::GradientKind::Lattice : a.gradients == "capture" ? bake::GradientKind::Capture : bake::GradientKind::None;
        o.measuredGradients = a.gradientBricks == "measured";
        o.quality = a.quality == "draft" ? bake::Quality::Draft : a.quality == "high" ? bake::Quality::High : bake::Quality::Default;
        if (a.threads < 0) throw InvalidArgument("--threads: expected 0 (all cores) or more, got " + std::to_string(a.threads));
        // Every output checked before any work (folders, collisions, the scene itself), and
        // committed together after the bake: all of them or none.
        outputs.addInput(a.scene);
        if (root) {
            probeOut = outputs.add(a.output, "--output"), vdbOut = outputs.add(a.vdb, "--vdb");
            vtkOut = outputs.add(a.vtk, "--vtk"), reportOut = outputs.add(a.report, "--report");
        }
        if (root && !a.checkpoint.empty()) prepareCheckpointFolder(a.checkpoint);
        loaded = scene::loadScene(a.scene);
        if (!a.checkpoint.empty()) {
            o.checkpoint = a.checkpoint;
            o.checkpointKey = "binary " + binaryHash() + "; scene " + sceneHash(*loaded);
        }
    } catch (const Error& e) {
        if (!distribution()) throw;
        startError = e.what();
    }
    checkRanksAgree("bake " + a.scene, loaded ? runFingerprint(*loaded) : std::string(), startError);
    o.distribution = distribution();
    const auto limit = threadLimit(a.threads);
    const scene::Scene& s = *loaded;
    const scene::RayTracer tracer(s);

    if (root) sayWhyOnSignal(a);
    const bool tty = root && ::isatty(STDERR_FILENO);
    const auto start = std::chrono::steady_clock::now();
    auto progress = [&](int pass, std::size_t done, std::size_t total, double residual) {
        if (!tty) return;
        const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        const int width = 30, filled = int(width * double(done) / double(std::max<std::size_t>(1, total)));
        std::fprintf(stderr, "\r  pass %2d [%.*s%*s] %6zu/%zu probes  %.0f probes/s  residual %.2e  %.1fs ", pass, filled,
                     "==============================", width - filled, "", done, total, double(done) / std::max(1e-9, t), residual, t);
        std::fflush(stderr);
    };
    // The library names its options; the user reads the flags that set them.
    static const FlagNames kFlags = {{"BakeOptions::spacing", "--spacing"},   {"BakeOptions::order", "--order"},
                                     {"BakeOptions::cubeRes", "--cube-res"},  {"BakeOptions::supersample", "--supersample"},
                                     {"BakeOptions::bounces", "--bounces"},   {"BakeOptions::tolerance", "--tolerance"},
                                     {"BakeOptions::maxMemory", "--max-memory"}, {"a sparse lattice", "--sparse"},
                                     {"BakeOptions::levels", "--levels"},     {"BakeOptions::targetError", "--target-error"},
                                     {"BakeOptions::encodingLayout", "--encoding"}};
    bake::BakeReport r;
    lattice::ProbeField field;
    withFlagNames(kFlags, [&] {
        try {
            // A target without a spacing: candidate bakes choose the spacing (bake::bakeToTarget).
            field = bake::bakeToTarget(tracer, o, r, progress);
        } catch (const std::bad_alloc&) {
            throw Error("bake " + a.scene + ": out of memory (the estimate was " + mib(r.memoryEstimate) + " for " + std::to_string(r.probes) +
                        " probes; the limit " + mib(o.maxMemory) + "): use a larger --spacing, --sparse or a lower --order");
        }
    });
    if (tty) std::fprintf(stderr, "\n");

    if (root) {
        quietOnSignal(); // from here on the outputs are being written: the message would be wrong
        outputs.write(probeOut, [&](const std::filesystem::path& p) { lattice::writeProbeFile(p, field); });
        if (!vdbOut.empty()) outputs.write(vdbOut, [&](const std::filesystem::path& p) { exporter::writeVdb(p, field); });
        if (!vtkOut.empty()) outputs.write(vtkOut, [&](const std::filesystem::path& p) { exporter::writeVtk(p, field); });
    }
    nlohmann::json j = reportJson(r, field, a);
    std::string studyLines;
    if (a.gradientStudy) {
        // What gradients buy: the same error points, no gradients, each kind, and no
        // gradients at half the spacing.
        const bake::ErrorPoints pts = bake::makeErrorPoints(tracer, field, std::max(8, a.errorPoints), o.errorSamples, o.seed, o.distribution);
        nlohmann::json study = nlohmann::json::array();
        char line[256];
        std::snprintf(line, sizeof line, "  gradient study: irradiance error at %zu points between probes against the reference\n", pts.points.size());
        studyLines += line;
        struct Variant {
            const char* name;
            bake::GradientKind kind;
            double spacingScale;
            bool measured = true; // BakeOptions::measuredGradients
        };
        for (const Variant v : {Variant{"none", bake::GradientKind::None, 1.0}, Variant{"lattice", bake::GradientKind::Lattice, 1.0},
                                Variant{"capture", bake::GradientKind::Capture, 1.0}, Variant{"capture, every brick", bake::GradientKind::Capture, 1.0, false},
                                Variant{"none, half spacing", bake::GradientKind::None, 0.5}}) {
            bake::BakeOptions vo = o;
            vo.gradients = v.kind;
            vo.measuredGradients = v.measured;
            vo.spacing = field.layout.spacing * v.spacingScale;
            vo.levels = r.options.levels; // as the bake refined, though its spacing is now given
            vo.errorPoints = 0;
            vo.checkpoint.clear(); // the study's own bakes are not resumed
            const auto t0 = std::chrono::steady_clock::now();
            bake::BakeReport vr;
            const lattice::ProbeField vf = bake::bake(tracer, vo, vr);
            const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            const bake::ErrorEstimate e = bake::estimateError(vf, pts, {v.kind != bake::GradientKind::None, false});
            const bake::ErrorEstimate l = bake::estimateError(vf, pts, {v.kind != bake::GradientKind::None, true});
            std::snprintf(line, sizeof line, "    %-20s %6zu probes %8.2f s   trilinear mean %6.2f%% p95 %6.2f%%; leak-aware mean %6.2f%% p95 %6.2f%%\n",
                          v.name, vr.probes, secs, 100 * e.mean, 100 * e.p95, 100 * l.mean, 100 * l.p95);
            studyLines += line;
            study.push_back({{"gradients", v.name},
                             {"spacing", vo.spacing},
                             {"probes", vr.probes},
                             {"seconds", secs},
                             {"mean_relative_error", e.mean},
                             {"p95_relative_error", e.p95},
                             {"leak_aware_mean_relative_error", l.mean},
                             {"leak_aware_p95_relative_error", l.p95}});
        }
        j["gradient_study"] = study;
    }
    if (!root) return;
    if (!reportOut.empty()) {
        const std::string text = j.dump(2) + "\n";
        outputs.write(reportOut, [&](const std::filesystem::path& p) { writeWholeFile(p, text.data(), text.size(), a.report); });
    }
    outputs.commitAll();

    std::printf("nimbus bake %s\n", a.scene.c_str());
    if (!r.candidates.empty()) {
        std::printf("  search     the coarsest spacing whose bake meets %.1f%% mean (each measured at %d or more error points), then\n"
                    "             that bake at lower orders and with its runtime lights in the SH; the fewest bytes that meet it (p95 within 3x):\n",
                    100 * r.options.targetError, bake::kSearchErrorPoints);
        for (const auto& c : r.candidates) {
            const std::string what = c.representation.empty() ? "bake" : "  as " + c.representation;
            std::printf("             %-26s %7.4g m, %d levels, order %d, %zu runtime lights: %7zu probes, %9s, %6.2f s, leak-aware %6.2f%% mean, "
                        "%6.2f%% p95 (noise %.1f%%)%s\n",
                        what.c_str(), c.spacing, c.levels, c.order, c.runtimeLights, c.probes, mib(c.bytes).c_str(), c.seconds, 100 * c.meanError,
                        100 * c.p95Error, 100 * c.referenceNoise, c.chosen ? "  <- chosen" : "");
        }
    }
    std::printf("  lattice    %d x %d x %d at %.4g m (%zu bricks)\n", field.layout.dims.x, field.layout.dims.y, field.layout.dims.z,
                field.layout.spacing, field.bricks.size());
    std::printf("  probes     %zu baked, %zu skipped (sparse, %s saved), %zu invalid (%zu filled), %zu relocated\n", r.probes,
                r.skippedProbes, mib(r.memorySaved).c_str(), r.invalidProbes, r.filledProbes, r.relocatedProbes);
    if (r.gradientKeep.measured)
        std::printf("  gradients  kept in %zu of %zu bricks (error at %zu points in their cells: %.1f%% with every brick's, %.1f%% with none, %.1f%% as kept; %.2f s)\n",
                    r.gradientKeep.kept, r.gradientKeep.bricks, r.gradientKeep.points, 100 * r.gradientKeep.errorWith,
                    100 * r.gradientKeep.errorWithout, 100 * r.gradientKeep.errorKept, r.gradientKeep.seconds);
    for (const auto& l : r.levels)
        std::printf("  level %d    %.4g m: %zu of %zu cells refined (cell error %.1f%% mean, %.1f%% worst%s), %zu probes, %zu captures, %.2f s\n",
                    l.level, l.spacing, l.refined, l.candidates, 100 * l.meanCellError, 100 * l.worstCellError,
                    l.budgetReached ? (", " + budgetFlag(l.budget) + " reached" +
                                        (l.worstUnrefinedError > 0.0 ? " with " + std::to_string(int(std::lround(100 * l.worstUnrefinedError))) + "% left" : std::string(" before the level was measured"))).c_str() : "", l.probes,
                    l.captures, l.seconds);
    std::printf("  passes     %zu%s\n", r.passes.size(), r.converged ? " (converged)" : " (bounce limit)");
    if (!r.checkpointFile.empty()) {
        if (r.resumedAfterPass >= 0)
            std::printf("  checkpoint resumed after pass %d from %s; state written after every pass (%.2f s)\n", r.resumedAfterPass,
                        r.checkpointFile.string().c_str(), r.checkpointSeconds);
        else
            std::printf("  checkpoint state written after every pass to %s (%.2f s)\n", r.checkpointFile.string().c_str(), r.checkpointSeconds);
    }
    for (const auto& p : r.passes)
        std::printf("    pass %2d  %8.3f s  %12llu rays  residual %.3e\n", p.pass, p.seconds, static_cast<unsigned long long>(p.rays), p.residual);
    std::printf("  rays       %llu in %.2f s (%.1f M rays/s)\n", static_cast<unsigned long long>(r.rays), r.seconds, double(r.rays) / r.seconds * 1e-6);
    std::printf("  memory     estimate %s, peak %s%s\n", mib(r.memoryEstimate).c_str(), mib(r.peakMemory).c_str(),
                r.hitReplayBytes    ? (", hit replay at most " + mib(r.hitReplayBytes)).c_str()
                : r.lightCacheBytes ? (", light cache at most " + mib(r.lightCacheBytes)).c_str()
                                    : "");
    if (r.errorPoints > 0)
    {
        std::printf("  error      irradiance at %zu points where receivers are, against the reference (its noise %.2f%%):\n",
                    r.errorPoints, 100 * r.referenceStandardError);
        // Worst group first: the estimate must not look better by averaging the hard places away.
        for (const auto& g : r.errorGroups)
            std::printf("             %-13s %3zu points: trilinear %6.2f%% mean, %6.2f%% p95; leak-aware %6.2f%% mean, %6.2f%% p95\n",
                        g.group.c_str(), g.points, 100 * g.mean, 100 * g.p95, 100 * g.meanLeakAware, 100 * g.p95LeakAware);
        std::printf("             all           %3zu points: trilinear %6.2f%% mean, %6.2f%% p95; leak-aware %6.2f%% mean, %6.2f%% p95\n",
                    r.errorPoints, 100 * r.meanRelativeError, 100 * r.p95RelativeError, 100 * r.meanRelativeErrorLeakAware,
                    100 * r.p95RelativeErrorLeakAware);
    }
    if (r.options.dering)
        std::printf("  dering     %zu of %zu probes windowed to a non-negative irradiance (largest lambda %.3g)%s\n", r.deringWindowed,
                    r.deringProbes, r.deringLargestLambda,
                    r.deringSkipped ? (", " + std::to_string(r.deringSkipped) + " with a negative mean left as they are").c_str() : "");
    for (const auto& t : r.encodings)
        std::printf("  encoding   %s%s: %s file; irradiance change %.3f%% mean, %.3f%% p95; error %.2f%% mean, %.2f%% p95 (leak-aware)\n",
                    encodingLabel(t.order, t.encoding, t.layout, r).c_str(), t.chosen ? " (written)" : "", mib(t.fileBytes).c_str(), 100 * t.meanChange,
                    100 * t.p95Change, 100 * t.meanError, 100 * t.p95Error);
    bool targetMissed = false;
    if (r.options.targetError > 0.0 && r.errorPoints > 0) {
        targetMissed = r.meanRelativeErrorLeakAware > r.options.targetError;
        std::printf("  target     %.1f%% mean error: %s (%.2f%% mean leak-aware at the error points)\n", 100 * r.options.targetError,
                    targetMissed ? "not reached, the best within the budget was kept" : "reached", 100 * r.meanRelativeErrorLeakAware);
    }
    std::printf("%s", studyLines.c_str());
    std::printf("  wrote      %s", a.output.c_str());
    if (!a.vdb.empty()) std::printf(", %s", a.vdb.c_str());
    if (!a.vtk.empty()) std::printf(", %s", a.vtk.c_str());
    if (!a.report.empty()) std::printf(", %s", a.report.c_str());
    std::printf("\n");
    if (targetMissed && a.requireTarget) throw Error("bake " + a.scene + ": --require-target: the target error " + formatNumber(r.options.targetError) + " was not reached (the outputs were written)");
}

} // namespace

void addBakeCommand(CLI::App& app) {
    auto a = std::make_shared<BakeArgs>();
    CLI::App* b = app.add_subcommand("bake", "Bake a lattice of SH irradiance probes for a scene");
    b->add_option("SCENE", a->scene, "Scene JSON file")->required();
    b->add_option("-o,--output", a->output, "Output probe file (.nprobe)")->required();
    b->add_option("--spacing", a->spacing, "Probe spacing in metres, > 0 (default: from --quality; with --target-error, the coarsest whose bake meets it)");
    b->add_option("--order", a->order, "SH order 1 to 8 (default 3 = L2)");
    b->add_option("--cube-res", a->cubeRes, "Cube-map face resolution, 2 to 256 (default: from --quality)");
    b->add_option("--supersample", a->supersample, "Jittered rays per texel per axis (default 1)");
    b->add_option("--bounces", a->bounces, "Most radiosity passes after the direct pass, 0 to 1000; they stop at --tolerance (default: from --quality)");
    b->add_option("--tolerance", a->tolerance, "Stop when probe irradiance changes less than this, in [0, 1) (default: from --quality)");
    b->add_option("--gradients", a->gradients, "Per-probe gradients: none, lattice (default) or capture; kept only where they measurably help unless --gradient-bricks all")
        ->check(CLI::IsMember({"none", "lattice", "capture"}));
    b->add_option("--gradient-bricks", a->gradientBricks,
                  "With --gradients: measured (keep them only in the bricks where they lower the error measured at captures in the brick's cells) or all")
        ->check(CLI::IsMember({"measured", "all"}));
    b->add_flag("--sparse", a->sparse, "Allocate only bricks near geometry or in probe volumes");
    b->add_option("--threads", a->threads, "Worker threads (0 = all cores); results do not depend on it");
    b->add_option("--seed", a->seed, "Random seed (default 1)");
    b->add_option("--max-memory", a->maxMemory, "Refuse to bake above this memory estimate, 1M to 1073741824G (default: 3/4 of this machine's memory)");
    b->add_option("--quality", a->quality, "draft, default or high: spacing, cube resolution, bounces, tolerance and the target error of --levels")->check(CLI::IsMember({"draft", "default", "high"}));
    b->add_option("--error-points", a->errorPoints, "Points for the error estimate against the reference (0 = skip)");
    b->add_option("--levels", a->levels, "Finer levels (spacing / 2, / 4, / 8) where the measured error is above the target, 0 to 3 (default: 2 with --target-error or without --spacing, else 0)");
    b->add_option("--target-error", a->targetError, "Refine cells whose measured relative error is above this (0.1 = 10%; with levels the default is --quality's: draft 0.25, default 0.1, high 0.05)");
    b->add_option("--max-probes", a->maxProbes, "Probes over every level at most: refinement stops there, worst cells first (default: no limit)");
    b->add_option("--time-budget", a->timeBudget, "Seconds the bake may have taken when refinement adds probes: it stops there, worst cells first (default: no limit; the result then depends on the machine)");
    b->add_flag("--require-target", a->requireTarget, "Exit non-zero when the error estimate misses --target-error (the outputs are still written)");
    b->add_option("--encoding", a->encoding,
                  "How the file stores the probes' values: f32 (default), f16 (half floats: half the bytes; each value to 2^-11 relative), "
                  "f16-d8 (and the distance statistics in 8 bits: a third of the bytes), q8-d8 (and the SH as 8-bit ratios to each probe's L0), "
                  "each also as l1-… (the SH truncated to L1) and zh3-… (an L2 bake as L1 and one zonal L2 lobe along each probe's L1 "
                  "direction: 5 of 9 SH rows), "
                  "or auto (the smallest whose irradiance change at the error points is within 0.5% mean and 2% p95 of f32's)")
        ->check(CLI::IsMember({"f32", "f16", "f16-d8", "l1-f32", "l1-f16", "l1-f16-d8", "q8-d8", "l1-q8-d8", "zh3-f16", "zh3-f16-d8", "zh3-q8-d8", "auto"}));
    b->add_flag("--dering", a->dering,
                "Window each probe whose irradiance rings below zero (a bright sun baked into the SH) with the weakest heat-kernel window "
                "that keeps it non-negative; the others stay as they are");
    b->add_flag("--gradient-study", a->gradientStudy,
                "Also bake without gradients, with each kind, and at half the spacing, and report the error of each");
    b->add_option("--checkpoint", a->checkpoint,
                  "Folder for the radiosity passes' state, written after every pass: the same command resumes from the last complete pass, "
                  "on any number of ranks, with the same output (created when missing)");
    b->add_option("--vdb", a->vdb, "Also write the field as OpenVDB grids");
    b->add_option("--vtk", a->vtk, "Also write the field for ParaView (.vtp)");
    b->add_option("--report", a->report, "Write the bake report as JSON");
    b->callback([a] { runBake(*a); });
}

} // namespace nimbus::tools
