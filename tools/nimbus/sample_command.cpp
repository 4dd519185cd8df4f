// `nimbus sample FILE.nprobe --at x,y,z [--normal x,y,z] [--layer total|baked] [--sky-scale r,g,b] [--json]` and
// `nimbus sample FILE.nprobe --points FILE.csv` (x,y,z,nx,ny,nz per line → CSV r,g,b on stdout).
// Samples a baked probe field with the runtime library (nimbus::runtime).
#include "commands.h"

#include <nimbus/core/error.h>
#include <nimbus/runtime/probe_volume.h>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>

namespace nimbus::tools {

namespace {

struct SampleArgs {
    std::string file, at, normal = "0,1,0", points, layer = "total", skyScale;
    bool json = false, gradients = true, leakAware = true;
};

void runSample(const SampleArgs& a) {
    runtime::ProbeVolume v = runtime::ProbeVolume::load(a.file);
    if (!a.skyScale.empty()) {
        if (!v.hasSky())
            throw InvalidArgument("nimbus sample: --sky-scale: " + a.file + " has no sky layer (bake it with the environment's \"bake\": \"layer\")");
        const glm::dvec3 s = parsePoint(a.skyScale, "--sky-scale", 1e30);
        if (!(s.x >= 0.0 && s.y >= 0.0 && s.z >= 0.0))
            throw InvalidArgument("nimbus sample: --sky-scale: expected three numbers >= 0 (r,g,b), got '" + a.skyScale + "'");
        v.relightSky(glm::vec3(s));
    }
    runtime::SampleOptions o;
    o.gradients = a.gradients;
    o.leakAware = a.leakAware;
    o.layer = a.layer == "baked" ? runtime::Layer::Baked : runtime::Layer::Total;
    if (!a.points.empty()) {
        std::ifstream in(a.points);
        if (!in) throw FileError(a.points + ": " + (std::filesystem::exists(a.points) ? "cannot be read" : "no such file"));
        std::string line;
        int lineNo = 0;
        std::printf("r,g,b\n");
        while (std::getline(in, line)) {
            ++lineNo;
            if (line.empty() || line[0] == '#') continue;
            std::stringstream ss(line);
            float vals[6];
            for (int k = 0; k < 6; ++k) {
                std::string cell;
                if (!std::getline(ss, cell, ',')) throw FileError(a.points + ": line " + std::to_string(lineNo) + ": expected x,y,z,nx,ny,nz");
                char* end = nullptr;
                vals[k] = std::strtof(cell.c_str(), &end);
                if (end == cell.c_str() || !std::isfinite(vals[k]))
                    throw FileError(a.points + ": line " + std::to_string(lineNo) + ", column " + std::to_string(k + 1) +
                                    ": expected a finite number, got '" + cell + "'");
            }
            const glm::vec3 n(normalizeDirection({vals[3], vals[4], vals[5]}, a.points + ": line " + std::to_string(lineNo) + ": normal", line));
            const glm::vec3 e = v.irradiance({vals[0], vals[1], vals[2]}, n, o);
            std::printf("%.9g,%.9g,%.9g\n", double(e.x), double(e.y), double(e.z));
        }
        return;
    }
    if (a.at.empty()) throw InvalidArgument("nimbus sample: expected --at x,y,z or --points FILE.csv");
    // The runtime computes in float: every coordinate must stay far inside float range.
    const glm::vec3 p(parsePoint(a.at, "--at", 1e30)), n(parseDirection(a.normal, "--normal"));
    const glm::vec3 e = v.irradiance(p, n, o);
    std::vector<glm::vec3> sh(std::size_t(v.order() * v.order()));
    v.radianceSH(p, n, o, sh);
    if (a.json) {
        nlohmann::json j;
        j["irradiance"] = {e.x, e.y, e.z};
        j["sh"] = nlohmann::json::array();
        for (const auto& c : sh) j["sh"].push_back({c.x, c.y, c.z});
        j["layer"] = a.layer;
        // The light layers: each runtime light's visibility and direct irradiance here, and
        // the baked SH's irradiance (the total without the runtime lights' direct light).
        if (v.hasSky()) {
            const glm::vec3 es = v.skyIrradiance(p, n, o);
            const glm::vec3 s = v.skyScale();
            j["sky"] = {{"irradiance", {es.x, es.y, es.z}}, {"scale", {s.x, s.y, s.z}}};
        }
        if (!v.runtimeLights().empty()) {
            runtime::SampleOptions baked = o;
            baked.layer = runtime::Layer::Baked;
            const glm::vec3 eb = v.irradiance(p, n, baked);
            std::vector<float> vis(v.runtimeLights().size());
            v.lightVisibility(p, n, o, vis);
            const float len = glm::length(n);
            const glm::vec3 dir = len > 0.0f ? n / len : glm::vec3(0, 1, 0);
            nlohmann::json lights = nlohmann::json::array();
            static const char* kTypes[] = {"point", "spot", "directional", "sphere", "rect"};
            for (std::size_t l = 0; l < vis.size(); ++l) {
                const lattice::RuntimeLight& rl = v.runtimeLights()[l];
                const glm::vec3 d = vis[l] * lattice::directIrradiance(rl, p, dir);
                lights.push_back({{"name", rl.name}, {"type", kTypes[int(rl.type)]}, {"visibility", vis[l]}, {"direct", {d.x, d.y, d.z}}});
            }
            j["layers"] = {{"baked", {eb.x, eb.y, eb.z}}, {"runtime_lights", lights}};
        }
        std::printf("%s\n", j.dump(2).c_str());
        return;
    }
    std::printf("irradiance %.6g %.6g %.6g W/m^2 at (%g, %g, %g) facing (%g, %g, %g)\n", double(e.x), double(e.y), double(e.z),
                double(p.x), double(p.y), double(p.z), double(n.x), double(n.y), double(n.z));
    for (std::size_t i = 0; i < sh.size(); ++i) std::printf("  sh %2zu %13.6g %13.6g %13.6g\n", i, double(sh[i].x), double(sh[i].y), double(sh[i].z));
}

} // namespace

void addSampleCommand(CLI::App& app) {
    auto a = std::make_shared<SampleArgs>();
    CLI::App* s = app.add_subcommand("sample", "Sample a baked probe file with the runtime library");
    s->add_option("FILE", a->file, "Probe file (.nprobe)")->required();
    s->add_option("--at", a->at, "Position x,y,z [m]");
    s->add_option("--normal", a->normal, "Normal x,y,z (default 0,1,0)");
    s->add_option("--points", a->points, "CSV of x,y,z,nx,ny,nz per line; prints r,g,b per line");
    s->add_flag("--json", a->json, "Machine-readable output");
    s->add_flag("!--no-gradients", a->gradients, "Do not extrapolate along gradients");
    s->add_flag("--leak-aware,!--no-leak-aware", a->leakAware, "Weight probes by visibility and normal (the default; --no-leak-aware: plain trilinear)");
    s->add_option("--sky-scale", a->skyScale, "r,g,b: relight a file with a sky layer under this multiple of the sky it was baked with");
    s->add_option("--layer", a->layer, "total (default) or baked: the probes' SH without the runtime lights' direct light")
        ->check(CLI::IsMember({"total", "baked"}));
    s->callback([a] { runSample(*a); });
}

} // namespace nimbus::tools
