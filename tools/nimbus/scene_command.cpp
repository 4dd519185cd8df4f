// `nimbus scene check SCENE` and
// `nimbus scene probe SCENE --at x,y,z --order N [--cube-res R] [--supersample S]
//                    [--reference SAMPLES] [--seed N] [--json]`
#include "commands.h"

#include <nimbus/core/error.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/reference/path_tracer.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/sh/convolution.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

namespace nimbus::tools {

namespace {

const char* lightTypeName(scene::LightType t) {
    switch (t) {
    case scene::LightType::Point: return "point";
    case scene::LightType::Spot: return "spot";
    case scene::LightType::Directional: return "directional";
    case scene::LightType::Sphere: return "sphere";
    case scene::LightType::Rect: return "rect";
    }
    return "?";
}

const char* environmentName(scene::EnvironmentType t) {
    switch (t) {
    case scene::EnvironmentType::None: return "none";
    case scene::EnvironmentType::Constant: return "constant";
    case scene::EnvironmentType::Image: return "image";
    case scene::EnvironmentType::Sky: return "sky (CIE clear)";
    }
    return "?";
}

nlohmann::json rgb(const glm::dvec3& v) { return nlohmann::json::array({v.x, v.y, v.z}); }

void runCheck(const std::string& path) {
    const scene::Scene s = scene::loadScene(path);
    const scene::Bounds b = s.bounds();
    std::size_t removed = 0;
    for (const auto& m : s.meshes) removed += m.degenerateTrianglesRemoved;
    std::printf("%s: valid nimbus scene\n", path.c_str());
    std::printf("  meshes     %zu (%zu triangles", s.meshes.size(), s.triangleCount());
    if (removed) std::printf(", %zu degenerate removed", removed);
    std::printf(")\n");
    for (const auto& m : s.meshes) std::printf("    %-20s %8zu triangles  %s\n", m.name.c_str(), m.triangles.size(), m.file.string().c_str());
    std::printf("  materials  %zu\n", s.materials.size());
    for (const auto& m : s.materials)
        std::printf("    %-20s albedo (%.3g, %.3g, %.3g)%s\n", m.name.c_str(), m.albedo.x, m.albedo.y, m.albedo.z,
                    m.emissive() ? "  emissive" : "");
    std::printf("  lights     %zu\n", s.lights.size());
    for (const auto& l : s.lights) std::printf("    %-20s %s\n", l.name.empty() ? "(unnamed)" : l.name.c_str(), lightTypeName(l.type));
    std::printf("  environment %s\n", environmentName(s.environment.type));
    if (!b.empty())
        std::printf("  bounds     (%.4g, %.4g, %.4g) to (%.4g, %.4g, %.4g) m\n", b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y, b.hi.z);
    std::printf("  probe volumes %zu\n", s.probeVolumes.size());
    if (!s.media.empty()) std::printf("  media      %zu\n", s.media.size());
    for (const auto& m : s.media) {
        scene::Bounds mb; // in the world: a placed grid's box is where its transform puts it
        for (int c = 0; c < 8; ++c) mb.extend(m.corner(c));
        std::printf("    %-20s %s, (%.4g, %.4g, %.4g) to (%.4g, %.4g, %.4g) m%s, sigma_t %s%.4g /m, albedo (%.3g, %.3g, %.3g), g %.3g\n",
                    m.name.empty() ? "(unnamed)" : m.name.c_str(), m.grid ? "vdb" : "homogeneous", mb.lo.x, mb.lo.y, mb.lo.z, mb.hi.x, mb.hi.y, mb.hi.z,
                    m.placed ? " (placed by its transform; these are its world bounds)" : "", m.grid ? "up to " : "", m.density, m.albedo.x, m.albedo.y,
                    m.albedo.z, m.g);
        if (m.grid)
            std::printf("    %-20s %d x %d x %d voxels of %.4g m%s from %s\n", "", m.grid->dims.x, m.grid->dims.y, m.grid->dims.z, m.grid->voxelSize,
                        m.placed ? " before its transform" : "", m.file.string().c_str());
    }
}

struct ProbeOptions {
    std::string scene;
    std::string at;
    int order = 3;
    int cubeRes = 16;
    int supersample = 1;
    std::uint64_t reference = 0;
    std::uint64_t seed = 1;
    bool json = false;
};

void runProbe(const ProbeOptions& o) {
    sh::requireOrder(o.order, kMaxCaptureOrder, "--order");
    if (o.cubeRes < 1 || o.cubeRes > 1024) throw InvalidArgument("--cube-res: expected 1 to 1024, got " + std::to_string(o.cubeRes));
    if (o.supersample < 1 || o.supersample > 16) throw InvalidArgument("--supersample: expected 1 to 16, got " + std::to_string(o.supersample));
    const glm::dvec3 at = parsePoint(o.at, "--at", kMaxSceneCoordinate);
    const scene::Scene s = scene::loadScene(o.scene);
    const scene::RayTracer tracer(s);
    const auto t0 = std::chrono::steady_clock::now();
    const sh::CubeProjection table(o.order, o.cubeRes);
    cubemap::CaptureOptions co;
    co.resolution = o.cubeRes;
    co.supersample = o.supersample;
    co.seed = o.seed;
    const auto environment = cubemap::prefilterEnvironment(s.environment, o.cubeRes * o.supersample); // as the bake sees it
    co.environment = environment.get();
    const sh::RadianceSH sh = cubemap::probeRadianceSH(tracer, at, co, table);
    const double captureMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

    std::unique_ptr<reference::RadianceSHEstimate> ref;
    double refMs = 0.0;
    if (o.reference > (std::uint64_t(1) << 32))
        throw InvalidArgument("--reference: expected 0 to 4294967296 path samples, got " + std::to_string(o.reference));
    if (o.reference > 0) {
        reference::ReferenceOptions ro;
        ro.samples = o.reference;
        ro.seed = o.seed;
        ro.media = false; // compared with the capture, which does not model media
        const auto t1 = std::chrono::steady_clock::now();
        ref = std::make_unique<reference::RadianceSHEstimate>(reference::radianceSH(tracer, at, o.order, ro));
        refMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
    }
    if (o.json) {
        nlohmann::json j;
        j["order"] = o.order;
        j["at"] = rgb(at);
        j["cube_res"] = o.cubeRes;
        j["kind"] = "radiance";
        j["light_transport"] = "direct: emitters, area lights, environment and delta lights (no bounces)";
        j["coefficients"] = nlohmann::json::array();
        for (const auto& c : sh.coefficients()) j["coefficients"].push_back(rgb(c));
        j["irradiance_up"] = rgb(sh::irradiance(sh, {0, 1, 0}));
        j["capture_ms"] = captureMs;
        if (ref) {
            nlohmann::json r;
            r["samples"] = ref->samples;
            r["light_transport"] = "all bounces (path tracing with Russian roulette)";
            r["coefficients"] = nlohmann::json::array();
            r["standard_errors"] = nlohmann::json::array();
            for (std::size_t i = 0; i < ref->mean.size(); ++i) {
                r["coefficients"].push_back(rgb(ref->mean[i]));
                r["standard_errors"].push_back(rgb(ref->standardError[i]));
            }
            r["irradiance_up"] = rgb(sh::irradiance(ref->mean, {0, 1, 0}));
            r["time_ms"] = refMs;
            j["reference"] = r;
        }
        std::printf("%s\n", j.dump(2).c_str());
        return;
    }
    std::printf("# radiance SH at (%g, %g, %g), order %d, cube 6x%dx%d (direct light: no bounces), %.2f ms\n", at.x, at.y,
                at.z, o.order, o.cubeRes, o.cubeRes, captureMs);
    if (ref) std::printf("# reference: %llu path samples, all bounces, %.0f ms; columns: value ± standard error\n",
                         static_cast<unsigned long long>(ref->samples), refMs);
    for (int i = 0; i < int(sh.size()); ++i) {
        const int l = sh::bandOf(i);
        const glm::dvec3 c = sh[std::size_t(i)];
        std::printf("  %4d %3d %3d %13.6g %13.6g %13.6g", i, l, i - l * (l + 1), c.x, c.y, c.z);
        if (ref) {
            const glm::dvec3 r = ref->mean[std::size_t(i)], e = ref->standardError[std::size_t(i)];
            std::printf("   | %11.5g±%-9.3g %11.5g±%-9.3g %11.5g±%-9.3g", r.x, e.x, r.y, e.y, r.z, e.z);
        }
        std::printf("\n");
    }
    const glm::dvec3 e = sh::irradiance(sh, {0, 1, 0});
    std::printf("# E(+Y) %g %g %g\n", e.x, e.y, e.z);
}

} // namespace

void addSceneCommand(CLI::App& app) {
    CLI::App* sc = app.add_subcommand("scene", "Scene tools: validate a scene, probe the light at a point");
    sc->require_subcommand(1);
    auto path = std::make_shared<std::string>();
    CLI::App* check = sc->add_subcommand("check", "Validate a scene JSON file and print a summary");
    check->add_option("SCENE", *path, "Scene JSON file")->required();
    check->callback([path] { runCheck(*path); });

    auto o = std::make_shared<ProbeOptions>();
    CLI::App* probe = sc->add_subcommand("probe", "Print the radiance SH a probe sees at a point");
    probe->add_option("SCENE", o->scene, "Scene JSON file")->required();
    probe->add_option("--at", o->at, "Probe position x,y,z in metres")->required();
    probe->add_option("--order", o->order, "SH order n (bands 0..n-1)")->required();
    probe->add_option("--cube-res", o->cubeRes, "Cube-map face resolution R (default 16)");
    probe->add_option("--supersample", o->supersample, "Jittered rays per texel per axis (default 1)");
    probe->add_option("--reference", o->reference, "Also run the reference path tracer with this many samples");
    probe->add_option("--seed", o->seed, "Random seed (default 1)");
    probe->add_flag("--json", o->json, "Machine-readable output");
    probe->callback([o] { runProbe(*o); });
}

} // namespace nimbus::tools
