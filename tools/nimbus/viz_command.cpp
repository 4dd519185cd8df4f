// `nimbus viz FILE.nprobe -o IMAGE.png [--mode spheres|slice|gradients|validity|levels] [--camera …]
//      [--size WxH] [--scene SCENE] [--slice-axis x|y|z] [--slice-at M] [--exposure E] [--json]`
// An offscreen VTK rendering of a baked probe field (nimbus::viz, docs/viz.md). Debian's VTK
// draws through GLX, so without a display the command starts its own Xvfb (display.cpp).
#include "commands.h"

#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/lattice/probe_field.h>
#include <nimbus/scene/scene.h>
#include <nimbus/viz/probe_viz.h>

#include <nlohmann/json.hpp>

#include <cctype>
#include <cmath>
#include <cstdio>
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
    bool json = false;
};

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
        {"spheres", viz::Mode::Spheres}, {"slice", viz::Mode::Slice}, {"gradients", viz::Mode::Gradients}, {"validity", viz::Mode::Validity}, {"levels", viz::Mode::Levels}};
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
    viz::VizReport rep;
    outputs.write(out, [&](const std::filesystem::path& p) { rep = viz::renderProbeField(field, o, p); });
    outputs.commitAll();
    if (a.json) {
        std::printf("%s\n", nlohmann::json{{"mode", a.mode},
                                           {"output", a.output},
                                           {"probes", rep.probes},
                                           {"invalid", rep.invalid},
                                           {"relocated", rep.relocated},
                                           {"filled", rep.filled},
                                           {"exposure", rep.exposure},
                                           {"colour_bar_max", rep.maxIrradiance},
                                           {"scene", scenePath}}
                                .dump(2)
                                .c_str());
    } else {
        if (!note.empty()) std::printf("viz: %s\n", note.c_str());
        std::printf("viz: %s: %d probes (%d invalid, %d relocated, %d filled), %s view -> %s\n", a.file.c_str(), rep.probes, rep.invalid,
                    rep.relocated, rep.filled, a.mode.c_str(), a.output.c_str());
    }
}

} // namespace

void addVizCommand(CLI::App& app) {
    auto va = std::make_shared<VizArgs>();
    CLI::App* cmd = app.add_subcommand("viz", "Render a probe field with VTK (offscreen PNG)");
    cmd->add_option("file", va->file, "Probe field (.nprobe)")->required();
    cmd->add_option("-o,--output", va->output, "Output PNG")->required();
    cmd->add_option("--mode", va->mode, "spheres (SH-shaded probes), slice, gradients, validity or levels")
        ->capture_default_str()
        ->check(CLI::IsMember({"spheres", "slice", "gradients", "validity", "levels"}));
    cmd->add_option("--camera", va->camera, "eye_x,eye_y,eye_z,target_x,target_y,target_z[,fov_degrees]");
    cmd->add_option("--size", va->size, "Image size WxH")->capture_default_str();
    cmd->add_option("--scene", va->scene, "Scene JSON whose meshes are drawn faintly (default: the one the field was baked from)");
    cmd->add_option("--slice-axis", va->sliceAxis, "slice: the plane's normal axis")->capture_default_str()->check(CLI::IsMember({"x", "y", "z"}));
    cmd->add_option("--slice-at", va->sliceAt, "slice: position along the axis [m] (default: the lattice's middle)");
    cmd->add_option("--exposure", va->exposure, "spheres: multiplies E/pi before display (0: automatic)")->capture_default_str();
    cmd->add_flag("--json", va->json, "Print the report as JSON");
    cmd->callback([va] { runViz(*va); });
}

} // namespace nimbus::tools
