// `nimbus cloud precompute [IN.vdb] -o OUT.vdb [--grid NAME] [--order N] [--bounces K]
//      [--albedo A] [--density-scale S] [--g G] [--tolerance T] [--directions D] [--refine N|auto] [--max-memory SIZE]
//      [--resolution R] [--seed N] [--threads N] [--json]`
// `nimbus cloud render OUT.vdb [--env IMAGE | --scene SCENE [--light-at x,y,z] | --sh FILE] [--camera …]
//      [--sun auto|none|x,y,z,r,g,b] -o IMAGE [--size WxH] [--frames N] [--exposure E] [--background] [--json]`
// `nimbus cloud render --scene SCENE --probes FILE.nprobe -o IMAGE [--camera …] [--size WxH] [--froxels WxHxD]
//      [--near D] [--reference N [--check-froxels K] [--seed S]] [--exposure E] [--json]` — the scene's fog (fog_render.h)
// Diffuse cloud PRT (nimbus::cloud, docs/cloud.md): precompute the transfer of an OpenVDB
// density grid (or of the built-in procedural cloud), then relight and ray-march it.
#include "commands.h"
#include "fog_render.h"
#include "memory_size.h"

#include <nimbus/cloud/medium.h>
#include <nimbus/cloud/render.h>
#include <nimbus/cloud/transfer.h>
#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/core/json_text.h>
#include <nimbus/core/limits.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/image/image.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/scene/scene.h>
#include <nimbus/sh/cubemap.h>
#include <nimbus/sh/projection.h>
#include <nimbus/sh/rotation.h>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <optional>
#include <numbers>
#include <sstream>

namespace nimbus::tools {

namespace {

struct PrecomputeArgs {
    std::string input, output, grid = "density";
    int order = 4, bounces = 256, directions = 0, resolution = 64, threads = 0;
    std::string refine = "1"; // a factor, or "auto"
    std::string maxMemory;    // empty: 3/4 of this machine's memory
    double albedo = 0.9, g = 0.0, tolerance = 1e-3;
    std::optional<double> densityScale; // unset: 1 for files, 2 for the procedural cloud
    std::uint64_t seed = 1;
    bool json = false;
};

struct RenderArgs {
    std::string input, output, env, scene, shFile, camera, lightAt, size = "512x512";
    std::string sun = "auto"; // auto, none, or x,y,z,r,g,b
    int frames = 1, threads = 0;
    double exposure = 1.0;
    bool json = false, background = false;
    FogRenderArgs fog; // with --probes: the scene's fog (fog_render.h)
    std::string fogLighting = "full";
};

// The cloud library names its options; the user typed flags.
const FlagNames kCloudFlags = {{"loadMedium's gridName", "--grid"},      {"cloud transfer: order", "--order"},
                               {"cloud transfer: bounces", "--bounces"},   {"cloud transfer: directions", "--directions"},
                               {"cloud transfer: tolerance", "--tolerance"}, {"proceduralCloud: resolution", "--resolution"},
                               {"renderCloud: camera", "--camera"},        {"cloud transfer: refine", "--refine"}, {"cloud transfer: maxMemory", "--max-memory"},
                               {"refineMedium", "--refine"}};

// Two significant digits, for the warnings' estimates.
std::string twoDigits(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2g", v);
    return buf;
}

void runPrecompute(const PrecomputeArgs& a) {
    if (a.order < 1 || a.order > kMaxFileOrder)
        throw InvalidArgument("--order: expected 1 to " + std::to_string(kMaxFileOrder) + ", got " + std::to_string(a.order));
    if (a.bounces < 0) throw InvalidArgument("--bounces: expected 0 or more, got " + std::to_string(a.bounces));
    if (!(a.albedo >= 0.0 && a.albedo <= 1.0)) throw InvalidArgument("--albedo: expected a value in [0, 1]");
    if (!(a.g > -1.0 && a.g < 1.0)) throw InvalidArgument("--g: expected a value in (-1, 1)");
    if (a.densityScale && !(*a.densityScale >= 0.0 && *a.densityScale <= 1e6))
        throw InvalidArgument("--density-scale: expected an extinction per unit density in [0, 1e6] 1/m, got " + formatNumber(*a.densityScale));
    if (!(a.tolerance >= 0.0 && a.tolerance < 1.0)) throw InvalidArgument("--tolerance: expected a fraction in [0, 1)");
    if (a.directions < 0 || a.directions > 65536) throw InvalidArgument("--directions: expected 0 (automatic) to 65536, got " + std::to_string(a.directions));
    if (a.resolution < 8 || a.resolution > 1024) throw InvalidArgument("--resolution: expected 8 to 1024 voxels, got " + std::to_string(a.resolution));
    int refine = 0;
    if (a.refine != "auto") {
        char* end = nullptr;
        const long v = std::strtol(a.refine.c_str(), &end, 10);
        if (a.refine.empty() || *end != '\0' || v < 1 || v > 15 || v % 2 == 0)
            throw InvalidArgument("--refine: expected an odd factor 1 to 15 or 'auto', got '" + a.refine + "'");
        refine = int(v);
    }
    const std::uint64_t maxMemory = parseSize(a.maxMemory);
    AtomicOutputSet outputs; // checked before any work
    outputs.addInput(a.input);
    const std::filesystem::path out = outputs.add(a.output, "--output");
    const auto limit = threadLimit(a.threads);
    cloud::Medium m = a.input.empty() ? cloud::proceduralCloud({a.resolution, 10.0, a.seed}) : cloud::loadMedium(a.input, a.grid);
    if (a.densityScale) m.densityScale = *a.densityScale;
    else if (!a.input.empty()) m.densityScale = 1.0;
    m.albedo = a.albedo;
    m.g = a.g;
    cloud::TransferOptions o;
    o.order = a.order;
    o.maxBounces = a.bounces;
    o.tolerance = a.tolerance;
    o.directions = a.directions;
    o.refine = refine;
    o.maxMemory = maxMemory;
    cloud::TransferReport rep;
    const std::string source = a.input.empty() ? "procedural cloud (" + std::to_string(a.resolution) + " voxels across)" : a.input;
    if (!a.json)
        std::printf("cloud: %s: %d x %d x %d voxels of %.4g m, %zu with density\n", source.c_str(), m.dims.x, m.dims.y, m.dims.z,
                    m.voxelSize, m.activeCount());
    const cloud::TransferField f = cloud::precomputeTransfer(m, o, rep, [&](const cloud::BounceReport& b) {
        if (!a.json)
            std::printf("  %s %2d: adds %8.4f%% of the transfer%s, %.2f s\n", b.bounce == 0 ? "direct" : "bounce", b.bounce, 100 * b.added,
                        b.bounce == 0 || !std::isfinite(b.remaining) ? "" : (", rest ~" + twoDigits(100 * b.remaining) + "%").c_str(), b.seconds);
    });
    // Both warnings go to stderr, so that --json stays one document.
    if (!rep.bounces.empty() && !rep.converged)
        std::fprintf(stderr, "cloud precompute: warning: stopped at the --bounces cap (%d) with %s of the transfer still to come; raise --bounces\n",
                     a.bounces,
                     std::isfinite(rep.bounces.back().remaining) ? ("about " + twoDigits(100 * rep.bounces.back().remaining) + "%").c_str()
                                                                  : "an unknown share");
    if (!rep.bounces.empty() && rep.refine == 1 && rep.maxVoxelOpticalDepth > cloud::kThickVoxel)
        std::fprintf(stderr, "cloud precompute: warning: voxels up to %s optical depths thick; one value per voxel cannot hold their lit skin, "
                             "so the cloud renders too dark (docs/cloud.md, \"Thick voxels\"): --refine auto would use %dx finer voxels\n",
                     twoDigits(rep.maxVoxelOpticalDepth).c_str(), cloud::automaticRefinement(cloud::effectiveMedium(m)));
    outputs.write(out, [&](const std::filesystem::path& p) { cloud::writeTransfer(p, f); });
    outputs.commitAll();
    if (a.json) {
        nlohmann::json j;
        j["input"] = source;
        j["dims"] = {m.dims.x, m.dims.y, m.dims.z};
        j["active_voxels"] = rep.activeVoxels;
        j["order"] = a.order;
        j["directions"] = rep.directions;
        j["refine"] = rep.refine;
        j["max_voxel_optical_depth"] = rep.maxVoxelOpticalDepth;
        j["converged"] = rep.converged;
        j["seconds"] = rep.seconds;
        j["bounces"] = nlohmann::json::array(); // the direct transfer, then each bounce (none when nothing scatters)
        for (const auto& b : rep.bounces) {
            nlohmann::json e = {{"bounce", b.bounce}, {"added", b.added}, {"seconds", b.seconds}};
            e["remaining"] = std::isfinite(b.remaining) ? nlohmann::json(b.remaining) : nlohmann::json(); // null: not estimated
            j["bounces"].push_back(e);
        }
        std::printf("%s\n", j.dump(2).c_str());
    } else if (rep.bounces.empty()) { // albedo 0 or no density: a zero transfer, nothing to iterate
        std::printf("cloud: order %d: nothing scatters (albedo %.4g, %zu voxels with density): a zero transfer, %.2f s -> %s\n", a.order, m.albedo,
                    rep.activeVoxels, rep.seconds, a.output.c_str());
    } else {
        std::printf("cloud: order %d, %d directions, %zu bounces%s, %.2f s -> %s\n", a.order, rep.directions, rep.bounces.size() - 1,
                    rep.converged ? " (converged)" : " (not converged)", rep.seconds, a.output.c_str());
    }
}

struct Lighting {
    sh::RadianceSH sh;
    std::optional<cloud::DeltaSun> sun; ///< a sun within `sh`, whose single scattering the render corrects
};

// `--sun`: auto or none (nullopt), or a delta sun x,y,z,r,g,b.
std::optional<cloud::DeltaSun> explicitSun(const std::string& text) {
    if (text == "auto" || text == "none") return std::nullopt;
    std::vector<double> v;
    try {
        v = parseNumbers(text, "--sun");
    } catch (const InvalidArgument&) {
    }
    if (v.size() != 6 || !(v[3] >= 0.0 && v[4] >= 0.0 && v[5] >= 0.0) || std::max({v[3], v[4], v[5]}) > kMaxRadiometricValue)
        throw InvalidArgument("--sun: expected auto, none, or x,y,z,r,g,b (a direction towards the sun and its irradiance, >= 0), got '" + text + "'");
    return cloud::DeltaSun{normalizeDirection({v[0], v[1], v[2]}, "--sun", text), {v[3], v[4], v[5]}};
}

// The lighting SH at the transfer's order: from a lat-long image, a scene's emitters seen
// from the cloud's centre, an SH file (nimbus sh project --json), or a built-in sky with a
// sun. Without a source, the built-in sky, whose sun an explicit --sun replaces.
sh::RadianceSH lightingSH(const RenderArgs& a, const cloud::TransferField& f, const image::Image* env, bool replaceBuiltInSun) {
    const int order = f.order;
    if (env) return sh::projectLatLong(order, sh::RgbImageView{env->width, env->height, env->rgb});
    if (!a.scene.empty()) {
        const scene::Scene s = scene::loadScene(a.scene);
        const scene::RayTracer tracer(s);
        cubemap::CaptureOptions co;
        co.resolution = 16;
        const auto environment = cubemap::prefilterEnvironment(s.environment, co.resolution);
        co.environment = environment.get();
        glm::dvec3 at = f.medium.centre();
        if (!a.lightAt.empty()) {
            at = parsePoint(a.lightAt, "--light-at", kMaxSceneCoordinate);
        }
        return cubemap::probeRadianceSH(tracer, at, co, sh::CubeProjection(order, co.resolution));
    }
    sh::RadianceSH out(order);
    if (!a.shFile.empty()) {
        const std::string text = readJsonText(a.shFile, "a lighting SH JSON file");
        nlohmann::json j;
        try {
            j = nlohmann::json::parse(text);
        } catch (const nlohmann::json::exception& e) {
            throw FileError(a.shFile + ": not JSON (" + e.what() + ")");
        }
        if (!j.contains("coefficients") || !j["coefficients"].is_array())
            throw FileError(a.shFile + ": /coefficients: expected an array of [r, g, b] (as nimbus sh project --json writes)");
        const auto& c = j["coefficients"];
        for (std::size_t k = 0; k < c.size() && k < std::size_t(order * order); ++k) {
            if (!c[k].is_array() || c[k].size() != 3 || !c[k][0].is_number() || !c[k][1].is_number() || !c[k][2].is_number())
                throw FileError(a.shFile + ": /coefficients/" + std::to_string(k) + ": expected [r, g, b]");
            out[int(k)] = glm::dvec3(c[k][0].get<double>(), c[k][1].get<double>(), c[k][2].get<double>());
            for (int ch = 0; ch < 3; ++ch)
                if (!(std::abs(out[int(k)][ch]) <= kMaxRadiometricValue))
                    throw FileError(a.shFile + ": /coefficients/" + std::to_string(k) + ": expected finite values within ±" +
                                    formatNumber(kMaxRadiometricValue) + " (nimbus's largest radiometric value), got " + formatNumber(out[int(k)][ch]));
        }
        return out;
    }
    return cloud::builtInSky(order, !replaceBuiltInSun);
}

// The lighting and its sun (--sun): auto takes the built-in sky's sun, or the sun of an --env
// image if it has one (findSun()); none corrects no sun (the similarity relation alone); an
// explicit sun is added to the lighting.
Lighting lighting(const RenderArgs& a, const cloud::TransferField& f) {
    const int given = int(!a.env.empty()) + int(!a.scene.empty()) + int(!a.shFile.empty());
    if (given > 1) throw InvalidArgument("--env, --scene, --sh: expected at most one lighting source");
    std::optional<image::Image> env;
    if (!a.env.empty()) {
        env = image::readImage(a.env);
        if (env->width != 2 * env->height)
            throw FileError(a.env + ": expected a lat-long (2:1) environment, got " + std::to_string(env->width) + " x " + std::to_string(env->height));
    }
    const std::optional<cloud::DeltaSun> sun = explicitSun(a.sun);
    Lighting out{lightingSH(a, f, env ? &*env : nullptr, sun.has_value()), sun};
    if (sun) {
        const sh::RadianceSH s = cloud::sunSH(*sun, f.order);
        for (int k = 0; k < f.order * f.order; ++k) out.sh[k] += s[k];
    } else if (a.sun == "auto") {
        if (env) out.sun = cloud::findSun(sh::RgbImageView{env->width, env->height, env->rgb});
        else if (given == 0) out.sun = cloud::builtInSun();
    }
    return out;
}

// `--probes`: the scene's fog lit by a bake, not a cloud; the cloud's own options do not apply.
void runSceneFog(const RenderArgs& a) {
    if (!a.input.empty()) throw InvalidArgument("--probes: renders the --scene's fog; expected no cloud transfer '" + a.input + "' with it");
    if (a.scene.empty()) throw InvalidArgument("--probes: expected --scene, the scene whose media (fog) the probes light");
    if (!a.env.empty() || !a.shFile.empty() || !a.lightAt.empty() || a.background || a.frames != 1 || a.sun != "auto")
        throw InvalidArgument("--probes: the fog is lit by the probes alone; expected none of --env, --sh, --light-at, --background, --frames, --sun");
    FogRenderArgs f = a.fog;
    f.lighting = parseFogLighting(a.fogLighting);
    f.scene = a.scene;
    f.output = a.output;
    f.camera = a.camera;
    f.size = a.size;
    f.exposure = a.exposure;
    f.json = a.json;
    runFogRender(f);
}

void runRender(const RenderArgs& a) {
    const auto limit = threadLimit(a.threads);
    if (!a.fog.probes.empty()) return runSceneFog(a);
    if (a.input.empty()) throw InvalidArgument("input: expected a transfer .vdb from nimbus cloud precompute (or --scene with --probes for the scene's fog)");
    if (a.fog.reference > 0) throw InvalidArgument("--reference: expected --probes (the fog render's check)");
    if (a.frames < 1 || a.frames > 100000) throw InvalidArgument("--frames: expected 1 to 100000, got " + std::to_string(a.frames));
    if (!(a.exposure >= 0.0 && a.exposure <= 1e30)) throw InvalidArgument("--exposure: expected a finite factor >= 0, got " + formatNumber(a.exposure));
    const auto [w, h] = parseImageSize(a.size);
    (void)explicitSun(a.sun); // a malformed --sun is refused before any work
    // Every frame's file checked before any work, and all committed together at the end.
    AtomicOutputSet outputs;
    for (const std::string& in : {a.input, a.env, a.scene, a.shFile}) outputs.addInput(in);
    std::vector<std::filesystem::path> frameFiles;
    for (int frame = 0; frame < a.frames; ++frame) frameFiles.push_back(outputs.add(frameName(a.output, frame, a.frames), "--output"));
    const cloud::TransferField f = cloud::readTransfer(a.input);
    const Lighting light = lighting(a, f);
    cloud::Camera cam = cloud::defaultCamera(f.medium, w, h);
    parseCamera(a.camera, cam.eye, cam.target, cam.fovDegrees);
    nlohmann::json frames = nlohmann::json::array();
    std::string lines;
    // The radiance of every voxel, allocated and touched before any timing: relight_ms is the
    // dot products alone, the same on the first frame as on the others.
    std::vector<float> radiance(f.medium.voxelCount() * 3, 0.0f);
    for (int frame = 0; frame < a.frames; ++frame) {
        // The animation orbits the lighting (its sun, its sky) about +Y once over the frames.
        const glm::dmat3 orbit = sh::rotationAboutAxis({0, 1, 0}, 2 * std::numbers::pi * frame / a.frames);
        const sh::RadianceSH lit = sh::ShRotation(orbit, f.order).apply(light.sh);
        const auto t0 = std::chrono::steady_clock::now();
        cloud::relight(f, lit, radiance);
        const auto t1 = std::chrono::steady_clock::now();
        // The sun's optical depths, swept again as it orbits (Note [Forward scattering]); an
        // isotropic medium needs no correction.
        std::optional<cloud::SunScattering> sun;
        if (light.sun && f.g != 0.0) sun = cloud::sunScattering(f, {orbit * light.sun->direction, light.sun->irradiance});
        const auto t2 = std::chrono::steady_clock::now();
        image::Image img(w, h);
        img.rgb = cloud::renderCloud(f.medium, radiance, a.background ? &lit : nullptr, cam, {}, sun ? &*sun : nullptr);
        for (float& v : img.rgb) v *= float(a.exposure);
        const auto t3 = std::chrono::steady_clock::now();
        outputs.write(frameFiles[std::size_t(frame)], [&](const std::filesystem::path& p) { image::writeImage(p, img); });
        const double relightMs = 1e3 * std::chrono::duration<double>(t1 - t0).count();
        const double sunMs = 1e3 * std::chrono::duration<double>(t2 - t1).count();
        const double renderMs = 1e3 * std::chrono::duration<double>(t3 - t2).count();
        nlohmann::json fj{{"relight_ms", relightMs}, {"render_ms", renderMs}};
        if (sun) fj["sun_ms"] = sunMs;
        frames.push_back(fj);
        char line[512];
        if (sun)
            std::snprintf(line, sizeof line, "frame %d: relight %.2f ms, sun %.1f ms, render %.1f ms -> %s\n", frame, relightMs, sunMs, renderMs,
                          frameName(a.output, frame, a.frames).c_str());
        else
            std::snprintf(line, sizeof line, "frame %d: relight %.2f ms, render %.1f ms -> %s\n", frame, relightMs, renderMs,
                          frameName(a.output, frame, a.frames).c_str());
        lines += line;
    }
    outputs.commitAll();
    if (!a.json) std::printf("%s", lines.c_str());
    if (a.json) std::printf("%s\n", nlohmann::json{{"frames", frames}}.dump(2).c_str());
}

} // namespace

void addCloudCommand(CLI::App& app) {
    CLI::App* cloudCmd = app.add_subcommand("cloud", "Diffuse cloud PRT on OpenVDB grids");
    cloudCmd->require_subcommand(1);

    auto pa = std::make_shared<PrecomputeArgs>();
    CLI::App* pre = cloudCmd->add_subcommand("precompute", "Precompute the SH transfer of a density grid (or the built-in procedural cloud)");
    pre->add_option("input", pa->input, "OpenVDB file with a float density grid (default: the procedural cloud)");
    pre->add_option("-o,--output", pa->output, "Output .vdb (density and transfer_NN grids)")->required();
    pre->add_option("--grid", pa->grid, "Density grid name")->capture_default_str();
    pre->add_option("--order", pa->order, "SH order (3 to 6 typical; 1 to 8)")->capture_default_str();
    pre->add_option("--bounces", pa->bounces, "Safety cap on scattering bounces (the iteration stops at --tolerance)")->capture_default_str();
    pre->add_option("--refine", pa->refine, "Precompute on voxels this many times finer (odd, 1 to 15), or 'auto' for thick media")->capture_default_str();
    pre->add_option("--max-memory", pa->maxMemory, "Refuse to precompute above this memory estimate, e.g. 8G (default: 3/4 of this machine's memory)");
    pre->add_option("--albedo", pa->albedo, "Single-scattering albedo")->capture_default_str();
    pre->add_option("--density-scale", pa->densityScale, "Extinction per unit density [1/m] (default: 1 for files, 2 for the procedural cloud)");
    pre->add_option("--g", pa->g, "Henyey-Greenstein asymmetry (similarity relation)")->capture_default_str();
    pre->add_option("--tolerance", pa->tolerance, "Stop when the estimated rest of the bounces is below this fraction")->capture_default_str();
    pre->add_option("--directions", pa->directions, "Sweep directions (0: max(64, 4 n^2))")->capture_default_str();
    pre->add_option("--resolution", pa->resolution, "Procedural cloud: voxels along its longest axis (8 to 1024)")->capture_default_str();
    pre->add_option("--seed", pa->seed, "Procedural cloud: seed")->capture_default_str();
    pre->add_option("--threads", pa->threads, "Worker threads (0: all cores)")->capture_default_str();
    pre->add_flag("--json", pa->json, "Print the report as JSON");
    pre->callback([pa] { withFlagNames(kCloudFlags, [&] { runPrecompute(*pa); }); });

    auto ra = std::make_shared<RenderArgs>();
    CLI::App* ren = cloudCmd->add_subcommand("render", "Relight a precomputed cloud and ray-march it into an image");
    ren->add_option("input", ra->input, "Transfer .vdb from nimbus cloud precompute (none with --probes)");
    ren->add_option("-o,--output", ra->output, "Output image (.exr, .hdr, .pfm, .png); with --frames N, NAME_0000.EXT …")->required();
    ren->add_option("--env", ra->env, "Lat-long environment image as the lighting");
    ren->add_option("--scene", ra->scene, "Scene whose emitters, seen from the cloud's centre, light it");
    ren->add_option("--sh", ra->shFile, "Lighting SH as JSON (nimbus sh project --json)");
    ren->add_option("--light-at", ra->lightAt, "With --scene: where in the scene the cloud's lighting is sampled (default: the cloud's centre)");
    ren->add_option("--camera", ra->camera, "eye_x,eye_y,eye_z,target_x,target_y,target_z[,fov_degrees]");
    ren->add_option("--sun", ra->sun,
                    "The sun whose single scattering is rendered with the Henyey-Greenstein phase: auto (the built-in sky's, or the "
                    "brightest light of an --env image), none (the similarity relation alone), or x,y,z,r,g,b added to the lighting")
        ->capture_default_str();
    ren->add_option("--size", ra->size, "Image size WxH")->capture_default_str();
    ren->add_option("--frames", ra->frames, "Frames: the lighting orbits about +Y once")->capture_default_str();
    ren->add_option("--exposure", ra->exposure, "Multiplies the image")->capture_default_str();
    ren->add_flag("--background", ra->background, "Show the lighting (its SH, clamped at 0) behind the cloud instead of black");
    ren->add_option("--probes", ra->fog.probes, "With --scene and no input: render the scene's fog (its media) lit by this bake (.nprobe), through a froxel grid");
    ren->add_option("--froxels", ra->fog.froxels, "With --probes: the froxel grid WxHxD (columns across, down, slices)")->capture_default_str();
    ren->add_option("--near", ra->fog.nearDistance, "With --probes: where the exponential slices start [m]")->capture_default_str();
    ren->add_option("--threads", ra->threads, "Worker threads (0: all cores); the image is the same for any count")->capture_default_str();
    ren->add_option("--fog-lighting", ra->fogLighting,
                    "With --probes: thin (the probes as if the fog were thin), shadowed (runtime lights dimmed through it), "
                    "full (the probes' SH seen through it too)")
        ->capture_default_str();
    ren->add_option("--reference", ra->fog.reference, "With --probes: check froxels against the path tracer with this many paths each");
    ren->add_option("--check-froxels", ra->fog.checkFroxels, "With --reference: how many froxels (drawn in front of surfaces, in media)")->capture_default_str();
    ren->add_option("--seed", ra->fog.seed, "With --reference: seed of the draw and the paths")->capture_default_str();
    ren->add_flag("--json", ra->json, R"(Print {"frames": [{"relight_ms": …, "sun_ms": … (with a sun), "render_ms": …}, …]})");
    ren->callback([ra] { withFlagNames(kCloudFlags, [&] { runRender(*ra); }); });
}

} // namespace nimbus::tools
