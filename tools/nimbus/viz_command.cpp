// `nimbus viz FILE.nprobe -o IMAGE.png [--mode spheres|slice|gradients|validity|levels|error] [--camera …]
//      [--size WxH] [--scene SCENE] [--slice-axis x|y|z] [--slice-at M] [--exposure E]
//      [--reference-points N] [--reference-samples S] [--slice-cells C] [--seed K] [--json]`
// An offscreen VTK rendering of a baked probe field (nimbus::viz, docs/viz.md). Debian's VTK
// draws through GLX, so without a display the command starts its own Xvfb (display.cpp).
#include "commands.h"

#include <nimbus/bake/error_estimate.h>
#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/lattice/probe_field.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/scene/scene.h>
#include <nimbus/viz/probe_viz.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>

namespace nimbus::tools {

namespace {

struct VizArgs {
    std::string file, output, mode = "spheres", camera, size = "960x720", scene, sliceAxis = "y";
    std::optional<double> sliceAt;
    double exposure = 0.0;
    int referencePoints = 64, sliceCells = 20;
    std::uint64_t referenceSamples = 1024, seed = 1;
    bool json = false;
};

// --mode error: what the error view shows and the figures the command prints.
struct ErrorView {
    std::size_t points = 0, sliceCells = 0, sliceMeasured = 0;
    double mean = 0.0, p95 = 0.0;
};

// Measures `field` against the reference path tracer, as the bake's report does (its groups
// of points, its floor, the runtime's default leak-aware sampling), at `referencePoints`
// points and at the centres of a slice's cells, and puts both into `o`.
ErrorView measureError(const VizArgs& a, const lattice::ProbeField& field, const scene::Scene& sc, viz::VizOptions& o) {
    const scene::RayTracer tracer(sc);
    const bake::SampleOptions so{field.hasGradients, true};
    const bake::ErrorPoints pts = bake::makeErrorPoints(tracer, field, a.referencePoints, a.referenceSamples, a.seed);
    if (pts.points.empty())
        throw InvalidArgument("viz: error: no free-space point inside the lattice of " + a.file + " (is --scene the scene it was baked from?)");
    // The figures are the estimate's own (so they are the bake report's at its points); the
    // per-point errors colour the spheres.
    const bake::ErrorEstimate est = bake::estimateError(field, pts, so);
    const double floor = bake::errorFloor(pts);
    const std::vector<double> rel = bake::pointErrors(field, pts, so, floor);
    ErrorView v;
    v.points = rel.size();
    v.mean = est.mean;
    v.p95 = est.p95;
    for (std::size_t k = 0; k < rel.size(); ++k) o.errorPoints.push_back({pts.points[k], rel[k]});
    if (a.sliceCells == 0) return v;
    // The slice: square cells across the lattice's cells' box, a.sliceCells along its longer side.
    const int ax = o.sliceAxis, u = (ax + 1) % 3, w = (ax + 2) % 3;
    const double h = 0.5 * field.layout.spacing;
    const glm::dvec3 lo = field.layout.origin - h, hi = field.layout.position(field.layout.dims - glm::ivec3(1)) + h;
    const double at = o.sliceAt ? *o.sliceAt : 0.5 * (lo[ax] + hi[ax]);
    const double cell = std::max(hi[u] - lo[u], hi[w] - lo[w]) / a.sliceCells;
    viz::ErrorSlice& sl = o.errorSlice;
    sl.nu = std::max(1, int(std::ceil((hi[u] - lo[u]) / cell - 1e-9)));
    sl.nv = std::max(1, int(std::ceil((hi[w] - lo[w]) / cell - 1e-9)));
    sl.origin = lo;
    sl.origin[ax] = at;
    sl.du = glm::dvec3(0.0);
    sl.du[u] = (hi[u] - lo[u]) / sl.nu;
    sl.dv = glm::dvec3(0.0);
    sl.dv[w] = (hi[w] - lo[w]) / sl.nv;
    std::vector<glm::dvec3> centres;
    for (int j = 0; j < sl.nv; ++j)
        for (int i = 0; i < sl.nu; ++i) centres.push_back(sl.origin + (i + 0.5) * sl.du + (j + 0.5) * sl.dv);
    glm::dvec3 normal(0.0);
    normal[ax] = 1.0;
    std::vector<std::size_t> kept;
    const bake::ErrorPoints slice = bake::referenceAt(tracer, field, centres, normal, a.referenceSamples, a.seed + 1, &kept);
    const std::vector<double> sliceRel = bake::pointErrors(field, slice, so, floor);
    sl.error.assign(centres.size(), std::nan(""));
    for (std::size_t k = 0; k < kept.size(); ++k) sl.error[kept[k]] = sliceRel[k];
    v.sliceCells = centres.size();
    v.sliceMeasured = kept.size();
    return v;
}

void runViz(const VizArgs& a) {
    // The image is a PNG (VTK's writer): another extension would be a PNG under a wrong name.
    std::string ext = std::filesystem::path(a.output).extension().string();
    for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
    if (ext != ".png") throw InvalidArgument("--output: " + a.output + ": expected a .png file (nimbus viz writes PNG), got '" + ext + "'");
    AtomicOutputSet outputs; // checked before any work
    outputs.addInput(a.file);
    const std::filesystem::path out = outputs.add(a.output, "--output");
    const auto [w, h] = parseImageSize(a.size);
    ensureDisplay("viz", w, h);
    static const std::map<std::string, viz::Mode> kModes{
        {"spheres", viz::Mode::Spheres}, {"slice", viz::Mode::Slice},   {"gradients", viz::Mode::Gradients},
        {"validity", viz::Mode::Validity}, {"levels", viz::Mode::Levels}, {"error", viz::Mode::Error}};
    const lattice::ProbeField field = lattice::readProbeFile(a.file);
    viz::VizOptions o;
    o.mode = kModes.at(a.mode);
    o.width = w;
    o.height = h;
    o.exposure = a.exposure;
    o.sliceAxis = a.sliceAxis == "x" ? 0 : a.sliceAxis == "y" ? 1 : 2;
    if (a.sliceAt && !(std::abs(*a.sliceAt) <= kMaxSceneCoordinate))
        throw InvalidArgument("--slice-at: expected a finite position within ±1e7 m, got " + formatNumber(*a.sliceAt));
    o.sliceAt = a.sliceAt;
    if (!a.camera.empty()) {
        viz::Camera c;
        parseCamera(a.camera, c.eye, c.target, c.fovDegrees);
        o.camera = c;
    }
    // Context meshes: --scene, else the scene the field was baked from when it can be found.
    std::string scenePath = a.scene;
    std::string note;
    if (scenePath.empty()) {
        const nlohmann::json params = nlohmann::json::parse(field.bakeParameters, nullptr, false);
        if (params.is_object() && params.contains("scene") && params["scene"].is_string()) {
            const std::filesystem::path baked = params["scene"].get<std::string>();
            if (std::filesystem::exists(baked))
                scenePath = baked.string();
            else
                note = "the scene it was baked from (" + baked.string() + ") is not here: no context meshes (give --scene)";
        }
    }
    std::unique_ptr<scene::Scene> context;
    if (!scenePath.empty()) {
        context = std::make_unique<scene::Scene>(scene::loadScene(scenePath));
        o.context = context.get();
    }
    ErrorView err;
    if (o.mode == viz::Mode::Error) {
        if (!context) throw InvalidArgument("--mode error: needs the scene to render the reference (give --scene)");
        err = measureError(a, field, *context, o);
    }
    viz::VizReport rep;
    outputs.write(out, [&](const std::filesystem::path& p) { rep = viz::renderProbeField(field, o, p); });
    outputs.commitAll();
    if (a.json) {
        nlohmann::json j{{"mode", a.mode},           {"output", a.output},        {"probes", rep.probes},
                         {"invalid", rep.invalid},   {"relocated", rep.relocated}, {"filled", rep.filled},
                         {"exposure", rep.exposure}, {"colour_bar_max", rep.maxIrradiance}, {"scene", scenePath}};
        if (o.mode == viz::Mode::Error)
            j["error"] = {{"points", err.points},           {"mean_relative_error", err.mean},    {"p95_relative_error", err.p95},
                          {"slice_cells", err.sliceCells},  {"slice_measured", err.sliceMeasured}, {"reference_samples", a.referenceSamples},
                          {"sampling", "leak-aware"}};
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        if (!note.empty()) std::printf("viz: %s\n", note.c_str());
        std::printf("viz: %s: %d probes (%d invalid, %d relocated, %d filled), %s view -> %s\n", a.file.c_str(), rep.probes, rep.invalid,
                    rep.relocated, rep.filled, a.mode.c_str(), a.output.c_str());
        if (o.mode == viz::Mode::Error)
            std::printf("viz: error against the reference (%llu samples, leak-aware sampling) at %zu points: %.1f%% mean, %.1f%% p95; "
                        "slice: %zu of %zu cells in free space\n",
                        static_cast<unsigned long long>(a.referenceSamples), err.points, 100 * err.mean, 100 * err.p95, err.sliceMeasured,
                        err.sliceCells);
    }
}

} // namespace

void addVizCommand(CLI::App& app) {
    auto va = std::make_shared<VizArgs>();
    CLI::App* cmd = app.add_subcommand("viz", "Render a probe field with VTK (offscreen PNG)");
    cmd->add_option("file", va->file, "Probe field (.nprobe)")->required();
    cmd->add_option("-o,--output", va->output, "Output PNG")->required();
    cmd->add_option("--mode", va->mode, "spheres (SH-shaded probes), slice, gradients, validity, levels or error (against the reference)")
        ->capture_default_str()
        ->check(CLI::IsMember({"spheres", "slice", "gradients", "validity", "levels", "error"}));
    cmd->add_option("--camera", va->camera, "eye_x,eye_y,eye_z,target_x,target_y,target_z[,fov_degrees]");
    cmd->add_option("--size", va->size, "Image size WxH")->capture_default_str();
    cmd->add_option("--scene", va->scene, "Scene JSON whose meshes are drawn faintly (default: the one the field was baked from)");
    cmd->add_option("--slice-axis", va->sliceAxis, "slice: the plane's normal axis")->capture_default_str()->check(CLI::IsMember({"x", "y", "z"}));
    cmd->add_option("--slice-at", va->sliceAt, "slice: position along the axis [m] (default: the lattice's middle)");
    cmd->add_option("--exposure", va->exposure, "spheres: multiplies E/pi before display (0: automatic)")->capture_default_str();
    cmd->add_option("--reference-points", va->referencePoints, "error: points where the bake's report measures, 1 to 100000")
        ->capture_default_str()
        ->check(CLI::Range(1, 100000));
    cmd->add_option("--reference-samples", va->referenceSamples, "error: reference paths per point, 16 to 1000000")
        ->capture_default_str()
        ->check(CLI::Range(std::uint64_t(16), std::uint64_t(1000000)));
    cmd->add_option("--slice-cells", va->sliceCells, "error: slice cells along its longer side, 0 (no slice) to 200")
        ->capture_default_str()
        ->check(CLI::Range(0, 200));
    cmd->add_option("--seed", va->seed, "error: seed of the points and the reference")->capture_default_str();
    cmd->add_flag("--json", va->json, "Print the report as JSON");
    cmd->callback([va] { runViz(*va); });
}

} // namespace nimbus::tools
