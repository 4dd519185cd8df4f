// study_prt: how well a PRT object placed in a bake is lit, against the path tracer.
//
// Places a mesh (default the Stanford bunny of ../shared/data, albedo 0.8) in a baked scene,
// computes its unshadowed, shadowed and interreflected transfer at each order asked, and lights
// it from the bake (prt::lightObject at 1 and 8 sample points), as a dynamic object is. The
// reference is the path tracer with the object placed in the scene: at N random vertices,
// ρ/π times the irradiance at the vertex with its normal, from a point nudged as the transfer's
// rays start (a thousandth of the way to its triangles' centroid). Also: today's plain probe
// evaluation (the runtime's irradiance at each vertex and normal, × ρ/π). Errors are relative,
// floored at 10% of the mean reference radiance as the bake report's are; the reference's own
// noise is printed. The probes were baked without the object, so the light it bounces onto the
// scene (and back) is in the reference alone.
//
// Usage: build/bin/study_prt --scene S.json --probes P.nprobe [--mesh M] [--at x,y,z] [--scale S]
//        [--spin DEG] [--vertices N] [--samples N] [--orders 3,4,6] [--directions N] [--seed N]
//        [--threads T] [--receivers N] [--dump FILE.csv]
// (prints a Markdown table: method × order × transfer kind → mean and p95 error, precompute
// seconds, runtime milliseconds a frame for every vertex (lighting and shading, medians of 21),
// bytes per vertex of the .nprt file; then LDPRT, the interreflected transfer fitted with 1, 2
// and 4 zonal lobes, shaded at rest: its fit error, error, fit seconds, shading and bytes, the
// lobes' alone; then, on a floor at the object's plane, the interreflected rows with the ground
// coupling (nimbus/prt/neighbourhood.h); then the ground around the object at N receivers
// (default 400; 0: none):
// probes only, with the neighbourhood transfer, and with the lights' ray-traced shadows)
#include <nimbus/core/random.h>
#include <nimbus/fields/shadow_field.h>
#include <nimbus/lattice/runtime_light.h>
#include <nimbus/prt/lobe_fit.h>
#include <nimbus/prt/neighbourhood_bake.h>
#include <nimbus/prt/probe_lighting.h>
#include <nimbus/prt/transfer.h>
#include <nimbus/reference/path_tracer.h>
#include <nimbus/runtime/probe_volume.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/scene/scene.h>
#include <nimbus/sh/rotation.h>

#include <tbb/global_control.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

using namespace nimbus;

namespace {

constexpr double kAlbedo = 0.8;
constexpr double kCentroidNudge = 1e-3; // as the transfer's rays (volume/prt/src/transfer.cpp)

glm::dvec3 parseVec(const char* text) {
    glm::dvec3 v(0.0);
    if (std::sscanf(text, "%lf,%lf,%lf", &v.x, &v.y, &v.z) != 3) {
        std::fprintf(stderr, "study_prt: expected x,y,z, got '%s'\n", text);
        std::exit(2);
    }
    return v;
}

double luminance(const glm::dvec3& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }

template <class F>
double medianMs(int runs, F&& f) {
    std::vector<double> t;
    for (int r = 0; r < runs; ++r) {
        const auto a = std::chrono::steady_clock::now();
        f();
        t.push_back(1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
    }
    std::nth_element(t.begin(), t.begin() + std::ptrdiff_t(t.size() / 2), t.end());
    return t[t.size() / 2];
}

struct Errors {
    double mean = 0.0, p95 = 0.0;
    double freeMean = 0.0, freeP95 = 0.0; ///< the vertices away from contact
};

// Relative errors, floored at 10% of the mean reference; over every vertex, and over those
// whose `contact` is false.
Errors errorsOf(const std::vector<double>& value, const std::vector<double>& reference, const std::vector<char>& contact) {
    double meanRef = 0.0;
    for (const double r : reference) meanRef += r / double(reference.size());
    std::vector<double> all, away;
    for (std::size_t i = 0; i < value.size(); ++i) {
        const double e = std::abs(value[i] - reference[i]) / std::max(reference[i], 0.1 * meanRef);
        all.push_back(e);
        if (!contact[i]) away.push_back(e);
    }
    const auto stats = [](std::vector<double>& e, double& mean, double& p95) {
        if (e.empty()) return;
        for (const double x : e) mean += x / double(e.size());
        std::sort(e.begin(), e.end());
        p95 = e[std::min(e.size() - 1, std::size_t(0.95 * double(e.size())))];
    };
    Errors out;
    stats(all, out.mean, out.p95);
    stats(away, out.freeMean, out.freeP95);
    return out;
}

// Each runtime light's direct irradiance at p with normal n, shadowed by a ray through `world`
// (what an engine's shadow maps give; a rect light as a point at its centre).
glm::dvec3 shadowedDirect(const runtime::ProbeVolume& probes, const scene::RayTracer& world, const glm::dvec3& p, const glm::dvec3& n) {
    glm::dvec3 sum(0.0);
    for (const lattice::RuntimeLight& l : probes.runtimeLights()) {
        const lattice::Incident in = lattice::incidentLight(l, glm::vec3(p));
        const glm::dvec3 towards(in.towards);
        const double cosine = glm::dot(n, towards);
        if (cosine <= 0.0) continue;
        glm::dvec3 lightAt(l.position);
        if (l.type == lattice::RuntimeLightType::Rect) lightAt += 0.5 * glm::dvec3(l.edgeU + l.edgeV);
        const double distance = l.type == lattice::RuntimeLightType::Directional ? 1e30 : glm::length(lightAt - p);
        scene::Ray ray;
        ray.origin = glm::vec3(world.offsetFrom(p, n, towards));
        ray.direction = glm::vec3(towards);
        ray.tfar = float(std::min(distance * (1.0 - 1e-4), 1e30));
        if (!world.occluded(ray)) sum += cosine * glm::dvec3(in.irradiance);
    }
    return sum;
}

} // namespace

int main(int argc, char** argv) {
    std::string scenePath, probesPath, dumpPath;
    std::string meshPath = std::string(NIMBUS_SOURCE_DIR) + "/../shared/data/meshes/bunny00.off";
    glm::dvec3 at(0.42, 0.1, 0.15);
    double scale = 0.2, spin = 0.0;
    int vertices = 1000, directions = 1024, threads = 0, receivers = 400;
    std::uint64_t samples = 16384, seed = 2026;
    std::vector<int> orders{3, 4, 6};
    for (int i = 1; i < argc; ++i) {
        const auto next = [&] {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "study_prt: %s needs a value\n", argv[i]);
                std::exit(2);
            }
            return argv[++i];
        };
        if (!std::strcmp(argv[i], "--scene")) scenePath = next();
        else if (!std::strcmp(argv[i], "--probes")) probesPath = next();
        else if (!std::strcmp(argv[i], "--mesh")) meshPath = next();
        else if (!std::strcmp(argv[i], "--at")) at = parseVec(next());
        else if (!std::strcmp(argv[i], "--scale")) scale = std::atof(next());
        else if (!std::strcmp(argv[i], "--spin")) spin = std::atof(next());
        else if (!std::strcmp(argv[i], "--vertices")) vertices = std::atoi(next());
        else if (!std::strcmp(argv[i], "--samples")) samples = std::strtoull(next(), nullptr, 10);
        else if (!std::strcmp(argv[i], "--directions")) directions = std::atoi(next());
        else if (!std::strcmp(argv[i], "--seed")) seed = std::strtoull(next(), nullptr, 10);
        else if (!std::strcmp(argv[i], "--threads")) threads = std::atoi(next());
        else if (!std::strcmp(argv[i], "--dump")) dumpPath = next();
        else if (!std::strcmp(argv[i], "--receivers")) receivers = std::atoi(next());
        else if (!std::strcmp(argv[i], "--orders")) {
            orders.clear();
            std::stringstream ss(next());
            for (std::string t; std::getline(ss, t, ',');) orders.push_back(std::atoi(t.c_str()));
        } else {
            std::fprintf(stderr, "study_prt: unknown argument %s\n", argv[i]);
            return 2;
        }
    }
    if (scenePath.empty() || probesPath.empty()) {
        std::fprintf(stderr, "usage: study_prt --scene S.json --probes P.nprobe [--mesh M] [--at x,y,z] [--scale S] ...\n");
        return 2;
    }
    if (!std::filesystem::exists(meshPath)) {
        std::fprintf(stderr, "study_prt: %s not found (the bunny is in ../shared/data; give --mesh)\n", meshPath.c_str());
        return 2;
    }
    std::unique_ptr<tbb::global_control> limit;
    if (threads > 0) limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);
    try {
        const scene::Scene sc = scene::loadScene(scenePath);
        const runtime::ProbeVolume probes = runtime::ProbeVolume::load(probesPath);
        scene::Scene objectScene;
        objectScene.materials.push_back(scene::Material{"object", glm::dvec3(kAlbedo), glm::dvec3(0.0), nullptr, ""});
        scene::ImportedMesh imported = scene::importMesh(meshPath, glm::dmat4(1.0));
        imported.mesh.materials.assign(imported.mesh.triangles.size(), 0);
        objectScene.meshes.push_back(imported.mesh);
        const scene::RayTracer objectTracer(objectScene);

        // Every transfer: order × kind, timed.
        const prt::TransferKind kinds[3] = {prt::TransferKind::Unshadowed, prt::TransferKind::Shadowed, prt::TransferKind::Interreflected};
        struct Run {
            int order;
            prt::TransferKind kind;
            prt::TransferField field;
        };
        std::vector<Run> runs;
        for (const int order : orders)
            for (const prt::TransferKind kind : kinds) {
                prt::TransferOptions o;
                o.order = order;
                o.kind = kind;
                o.directions = directions;
                runs.push_back({order, kind, prt::computeTransfer(objectTracer, o)});
                std::fprintf(stderr, "study_prt: %s order %d: %.2f s\n", prt::transferKindName(kind), order, runs.back().field.seconds);
            }
        const prt::TransferField& f0 = runs.front().field;

        // The pose: the box's centre at --at, turned --spin degrees about +Y.
        const prt::VertexBounds box = prt::vertexBounds(f0.positions);
        const glm::dvec3 lo(box.lo), hi(box.hi);
        prt::ObjectPose pose;
        pose.rotation = sh::rotationAboutAxis({0.0, 1.0, 0.0}, spin * std::numbers::pi / 180.0);
        pose.scale = scale;
        pose.translation = at - scale * (pose.rotation * (0.5 * (lo + hi)));

        // The reference scene: the scene with the object placed in it.
        scene::Scene placed = sc;
        placed.materials.push_back(objectScene.materials.front());
        scene::Mesh m = imported.mesh;
        for (glm::vec3& p : m.positions) p = glm::vec3(pose.toWorld(glm::dvec3(p)));
        for (glm::vec3& n : m.normals) n = glm::vec3(pose.rotation * glm::dvec3(n));
        m.materials.assign(m.triangles.size(), std::uint32_t(placed.materials.size() - 1));
        placed.meshes.push_back(std::move(m));
        const scene::RayTracer world(placed);

        // Random vertices with a normal, and where their reference rays start.
        std::vector<glm::dvec3> centroidSum(f0.vertexCount(), glm::dvec3(0.0));
        std::vector<double> areaSum(f0.vertexCount(), 0.0);
        for (const glm::uvec3& t : f0.triangles) {
            const glm::dvec3 a(f0.positions[t.x]), b(f0.positions[t.y]), c(f0.positions[t.z]);
            const double area = 0.5 * glm::length(glm::cross(b - a, c - a));
            for (int k = 0; k < 3; ++k) {
                centroidSum[t[k]] += area * (a + b + c) / 3.0;
                areaSum[t[k]] += area;
            }
        }
        SplitMix64 rng(seed);
        std::vector<std::size_t> chosen;
        for (int attempt = 0; attempt < 100 * vertices && int(chosen.size()) < vertices; ++attempt) {
            const std::size_t v = std::size_t(rng.uniform() * double(f0.vertexCount())) % f0.vertexCount();
            if (glm::length(f0.normals[v]) > 0.5f && areaSum[v] > 0.0) chosen.push_back(v);
        }
        // Contact: the scene (without the object) within a tenth of the object's size along the
        // vertex normal; there the object shadows what the vertex sees, which no transfer of
        // the object alone and no bake without it can know.
        const scene::RayTracer sceneTracer(sc);
        const double contactDistance = 0.1 * scale * glm::length(hi - lo);
        std::vector<char> contact;
        for (const std::size_t v : chosen) {
            const glm::dvec3 n = pose.rotation * glm::dvec3(f0.normals[v]);
            contact.push_back(sceneTracer.freeDistance(pose.toWorld(glm::dvec3(f0.positions[v])) + 1e-4 * n, n) < contactDistance);
        }
        std::size_t contacts = 0;
        for (const char c : contact) contacts += std::size_t(c);
        std::vector<double> reference, noise;
        reference::ReferenceOptions ro;
        ro.samples = samples;
        const auto tRef = std::chrono::steady_clock::now();
        for (std::size_t i = 0; i < chosen.size(); ++i) {
            const std::size_t v = chosen[i];
            const glm::dvec3 n(f0.normals[v]);
            glm::dvec3 nudge = kCentroidNudge * (centroidSum[v] / areaSum[v] - glm::dvec3(f0.positions[v]));
            const double below = glm::dot(nudge, n);
            if (below < 0.0) nudge -= below * n;
            ro.seed = seed + i;
            const reference::IrradianceEstimate e =
                reference::irradiance(world, pose.toWorld(glm::dvec3(f0.positions[v]) + nudge), pose.rotation * n, ro);
            reference.push_back(kAlbedo / std::numbers::pi * luminance(e.mean));
            noise.push_back(kAlbedo / std::numbers::pi * luminance(e.standardError));
        }
        const double refSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tRef).count();
        // What an engine's shadow maps add to a layer-Baked shading: each runtime light's direct
        // light at the vertex, shadowed by a ray through the scene with the object in it (a
        // sphere or rect light as a point at its centre).
        std::vector<double> engineDirect;
        for (const std::size_t v : chosen)
            engineDirect.push_back(kAlbedo / std::numbers::pi *
                                   luminance(shadowedDirect(probes, world, pose.toWorld(glm::dvec3(f0.positions[v])), pose.rotation * glm::dvec3(f0.normals[v]))));
        double meanRef = 0.0, meanNoise = 0.0;
        for (std::size_t i = 0; i < reference.size(); ++i) {
            meanRef += reference[i] / double(reference.size());
            meanNoise += noise[i] / std::max(reference[i], 1e-30) / double(reference.size());
        }
        std::printf("study_prt: %s, %zu vertices, at (%.3g, %.3g, %.3g) scale %.3g in %s lit by %s (order %d, %zu runtime lights)\n", meshPath.c_str(),
                    f0.vertexCount(), at.x, at.y, at.z, scale, scenePath.c_str(), probesPath.c_str(), probes.order(), probes.runtimeLights().size());
        std::printf("study_prt: reference at %zu vertices, %llu paths each (%.1f s): mean exit radiance %.4g, its own noise %.2f%% (mean relative standard error)\n\n",
                    chosen.size(), static_cast<unsigned long long>(samples), refSeconds, meanRef, 100.0 * meanNoise);

        std::printf("study_prt: %zu of the vertices are in contact (the scene within %.3g m along the normal); the error columns without them follow\n\n", contacts,
                    contactDistance);
        std::printf("| method | order | transfer | points | mean error | p95 error | mean, no contact | p95, no contact | precompute [s] | lighting [ms] | shade [ms] | bytes/vertex |\n");
        std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        std::vector<std::vector<double>> dump;
        std::vector<std::string> dumpNames;
        // Today's evaluation: the runtime's irradiance at the vertex with its normal.
        {
            const std::size_t V = f0.vertexCount();
            std::vector<std::vector<float>> soa(9, std::vector<float>(V));
            for (std::size_t v = 0; v < V; ++v) {
                const glm::vec3 p(pose.toWorld(glm::dvec3(f0.positions[v]))), n(pose.rotation * glm::dvec3(f0.normals[v]));
                for (int k = 0; k < 3; ++k) {
                    soa[std::size_t(k)][v] = p[k];
                    soa[std::size_t(3 + k)][v] = n[k];
                }
            }
            const double ms = medianMs(21, [&] { probes.irradianceBatch(soa[0], soa[1], soa[2], soa[3], soa[4], soa[5], soa[6], soa[7], soa[8]); });
            std::vector<double> value;
            for (const std::size_t v : chosen)
                value.push_back(kAlbedo / std::numbers::pi * luminance(glm::dvec3(soa[6][v], soa[7][v], soa[8][v])));
            const Errors e = errorsOf(value, reference, contact);
            std::printf("| plain probes (irradiance at each vertex and normal) | %d | — | %zu | %.1f%% | %.1f%% | %.1f%% | %.1f%% | — | %.2f | — | — |\n", probes.order(), V,
                        100 * e.mean, 100 * e.p95, 100 * e.freeMean, 100 * e.freeP95, ms);
            dump.push_back(value);
            dumpNames.push_back("plain");
        }
        for (const Run& r : runs)
            for (const int points : {1, 8, 0}) { // 0: one point, the baked layer, the lights by the engine
                if (points == 8 && r.kind != prt::TransferKind::Interreflected) continue;
                if (points == 0 && probes.runtimeLights().empty()) continue;
                prt::ProbeLightingOptions lo8;
                lo8.samplePoints = std::max(points, 1);
                if (points == 0) lo8.sample.layer = runtime::Layer::Baked;
                const prt::PackedTransfer packed = prt::packTransfer(r.field); // the runtime's layout
                prt::ObjectLighting lighting;
                const double lightMs = medianMs(21, [&] { lighting = prt::lightObject(probes, packed, pose, lo8); });
                std::vector<glm::vec3> out(r.field.vertexCount());
                const double shadeMs = medianMs(21, [&] { prt::shade(packed, lighting, out); });
                std::vector<double> value;
                for (std::size_t i = 0; i < chosen.size(); ++i)
                    value.push_back(luminance(glm::dvec3(out[chosen[i]])) + (points == 0 ? engineDirect[i] : 0.0));
                const Errors e = errorsOf(value, reference, contact);
                const double bytes = 4.0 * (9 + 3 * r.order * r.order) + 12.0 * double(r.field.triangles.size()) / double(r.field.vertexCount());
                std::printf("| PRT%s | %d | %s | %d | %.1f%% | %.1f%% | %.1f%% | %.1f%% | %.2f | %.3f | %.3f | %.0f |\n",
                            points == 0 ? " of the baked layer + the lights with ray-traced shadows" : "", r.order, prt::transferKindName(r.kind), std::max(points, 1),
                            100 * e.mean, 100 * e.p95, 100 * e.freeMean, 100 * e.freeP95, r.field.seconds, lightMs, shadeMs, bytes);
                dump.push_back(value);
                dumpNames.push_back(std::string(prt::transferKindName(r.kind)) + "_" + std::to_string(r.order) + (points == 0 ? "_engine" : "_" + std::to_string(points)));
            }
        // One lighting point, the object's centre: all of it, or (engine) the baked layer only.
        const auto centreLighting = [&](const prt::TransferField& field, bool engine) {
            prt::ProbeLightingOptions lo1;
            if (engine) lo1.sample.layer = runtime::Layer::Baked;
            return prt::lightObject(probes, field, pose, lo1);
        };
        // LDPRT: the interreflected transfer as K zonal lobes, shaded at rest (as a deformable
        // object's undeformed pose), with the lighting as the PRT rows, and as the engine rows.
        for (const Run& r : runs) {
            if (r.kind != prt::TransferKind::Interreflected) continue;
            for (const int k : {1, 2, 4}) {
                prt::LobeFitReport fit;
                const prt::LobeTransfer lobes = prt::fitLobes(r.field, k, &fit);
                for (const bool engine : {false, true}) {
                    if (engine && probes.runtimeLights().empty()) continue;
                    const prt::ObjectLighting lighting = centreLighting(r.field, engine);
                    std::vector<glm::vec3> out(r.field.vertexCount());
                    const prt::PackedLobes packedLobes = prt::packLobes(lobes); // the runtime's layout
                    const double shadeMs = medianMs(5, [&] { prt::shadeLobes(packedLobes, {}, lighting.sh.front(), out); });
                    std::vector<double> value;
                    for (std::size_t i = 0; i < chosen.size(); ++i) value.push_back(luminance(glm::dvec3(out[chosen[i]])) + (engine ? engineDirect[i] : 0.0));
                    const Errors e = errorsOf(value, reference, contact);
                    const double bytes = 4.0 * 9 + 12.0 * k * (1 + r.order);
                    std::printf("| LDPRT, %d lobes (fit error %.1f%% mean)%s | %d | interreflected | 1 | %.1f%% | %.1f%% | %.1f%% | %.1f%% | %.2f + %.2f | — | %.3f | %.0f |\n", k,
                                100 * fit.meanError, engine ? " + the lights with ray-traced shadows" : "", r.order, 100 * e.mean, 100 * e.p95, 100 * e.freeMean,
                                100 * e.freeP95, r.field.seconds, fit.seconds, shadeMs, bytes);
                    dump.push_back(value);
                    dumpNames.push_back("ldprt_" + std::to_string(r.order) + "_" + std::to_string(k) + (engine ? "_engine" : ""));
                }
            }
        }
        // Ground coupling (nimbus/prt/neighbourhood.h): the vertices that see the ground see the
        // object's own shadow and bounce on it, the floor's albedo the one under the object.
        {
            scene::Ray down;
            down.origin = glm::vec3(pose.toWorld(0.5 * (lo + hi)));
            down.direction = glm::vec3(0.0f, -1.0f, 0.0f);
            const scene::Hit g = sceneTracer.intersect(down);
            const bool floorUnder = g.hit() && g.kind == scene::HitKind::Surface && g.frontFace && g.geometricNormal.y > 0.9;
            const glm::vec3 groundAlbedo = floorUnder ? glm::vec3(sceneTracer.albedo(g)) : glm::vec3(0.0f);
            for (const Run& r : runs) {
                if (r.kind != prt::TransferKind::Interreflected) continue;
                prt::NeighbourhoodOptions no;
                no.resolution = 64;
                no.directions = directions;
                no.groundCoupling = true;
                const auto tg = std::chrono::steady_clock::now();
                const prt::NeighbourhoodTransfer nb = prt::computeNeighbourhood(r.field, no);
                const double gSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tg).count();
                // As nimbus prt render: only on a floor at the object's receiver plane.
                if (!floorUnder || !prt::onPlane(nb, glm::vec3(glm::transpose(pose.rotation) * (g.position - pose.translation) / scale))) {
                    std::printf("| PRT + ground coupling | %d | interreflected | — | not on a floor: no coupling | | | | | | | |\n", r.order);
                    continue;
                }
                const std::vector<glm::vec3> Lall = centreLighting(r.field, false).sh.front();
                for (const bool engine : {false, true}) {
                    if (engine && probes.runtimeLights().empty()) continue;
                    const prt::ObjectLighting lighting = centreLighting(r.field, engine);
                    std::vector<glm::vec3> out(r.field.vertexCount());
                    const double shadeMs = medianMs(21, [&] {
                        prt::shade(r.field, lighting.sh.front(), out);
                        prt::shadeGround(nb, Lall, groundAlbedo, out);
                    });
                    std::vector<double> value;
                    for (std::size_t i = 0; i < chosen.size(); ++i) value.push_back(luminance(glm::dvec3(out[chosen[i]])) + (engine ? engineDirect[i] : 0.0));
                    const Errors e = errorsOf(value, reference, contact);
                    std::printf("| PRT + ground coupling (floor albedo %.2f)%s | %d | interreflected | 1 | %.1f%% | %.1f%% | %.1f%% | %.1f%% | %.2f + %.2f | — | %.3f | %.0f |\n",
                                luminance(glm::dvec3(groundAlbedo)), engine ? " of the baked layer + the lights with ray-traced shadows" : "", r.order, 100 * e.mean,
                                100 * e.p95, 100 * e.freeMean, 100 * e.freeP95, r.field.seconds, gSeconds, shadeMs,
                                4.0 * (9 + 6 * r.order * r.order) + 12.0 * double(r.field.triangles.size()) / double(r.field.vertexCount()));
                    dump.push_back(value);
                    dumpNames.push_back("ground_" + std::to_string(r.order) + (engine ? "_engine" : ""));
                }
            }
        }
        // Neighbourhood transfer: the ground around the object, against the path tracer with the
        // object in the scene. Receivers: points of the transfer's square where a ray down from
        // just above the plane meets an upward surface of the scene near it.
        if (receivers > 0) {
            const Run* inter = nullptr;
            for (const Run& r : runs)
                if (r.kind == prt::TransferKind::Interreflected && !inter) inter = &r;
            if (inter) {
                prt::NeighbourhoodOptions no;
                no.resolution = 64;
                no.directions = directions;
                const auto tn = std::chrono::steady_clock::now();
                const prt::NeighbourhoodTransfer nb = prt::computeNeighbourhood(inter->field, no);
                const double nbSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tn).count();
                prt::TransferField black = inter->field; // the shadow alone: a black object blocks and sends nothing
                std::fill(black.transfer.begin(), black.transfer.end(), 0.0f);
                const prt::NeighbourhoodTransfer shadowOnly = prt::computeNeighbourhood(black, no);
                const double planeWorld = pose.toWorld(glm::dvec3(0.0, double(nb.planeY), 0.0)).y;
                SplitMix64 prng(seed + 99);
                std::vector<glm::dvec3> pts, nrm;
                std::vector<double> alb;
                for (int attempt = 0; attempt < 50 * receivers && int(pts.size()) < receivers; ++attempt) {
                    const glm::dvec3 local(double(nb.centreX) + (prng.uniform() - 0.5) * double(nb.size), double(nb.planeY),
                                           double(nb.centreZ) + (prng.uniform() - 0.5) * double(nb.size));
                    glm::dvec3 from = pose.toWorld(local);
                    from.y = planeWorld + 0.05 * scale * double(nb.size);
                    scene::Ray ray;
                    ray.origin = glm::vec3(from);
                    ray.direction = glm::vec3(0.0f, -1.0f, 0.0f);
                    const scene::Hit h = sceneTracer.intersect(ray);
                    if (!h.hit() || h.kind != scene::HitKind::Surface || !h.frontFace || h.geometricNormal.y < 0.9) continue;
                    if (std::abs(h.position.y - planeWorld) > 0.03 * scale * double(nb.size)) continue;
                    if (world.occluded([&] { // not inside or under the object itself
                            scene::Ray up;
                            up.origin = glm::vec3(h.position + 1e-4 * h.geometricNormal);
                            up.direction = glm::vec3(0.0f, 1.0f, 0.0f);
                            up.tfar = float(1e-3 * scale);
                            return up;
                        }()))
                        continue;
                    pts.push_back(h.position);
                    nrm.push_back(h.geometricNormal);
                    alb.push_back(luminance(sceneTracer.albedo(h)));
                }
                std::vector<double> ref, probesOnly, withNb, engine, engineNb, engineSplit;
                prt::ProbeLightingOptions all, baked;
                baked.sample.layer = runtime::Layer::Baked;
                const std::vector<glm::vec3> Lall = prt::lightObject(probes, inter->field, pose, all).sh.front();
                const std::vector<glm::vec3> Lbaked = prt::lightObject(probes, inter->field, pose, baked).sh.front();
                runtime::SampleOptions bakedSample;
                bakedSample.layer = runtime::Layer::Baked;
                const glm::dmat3 toObject = glm::transpose(pose.rotation);
                for (std::size_t i = 0; i < pts.size(); ++i) {
                    ro.seed = seed + 7919 + i;
                    const glm::dvec3 p = pts[i], n = nrm[i];
                    ref.push_back(alb[i] / std::numbers::pi * luminance(reference::irradiance(world, p, n, ro).mean));
                    const double plainE = luminance(glm::dvec3(probes.irradiance(glm::vec3(p), glm::vec3(n))));
                    const glm::vec3 q((toObject * (p - pose.translation)) / scale);
                    const double dAll = luminance(glm::dvec3(prt::neighbourhoodRadiance(nb, q, Lall)));
                    const double dBaked = luminance(glm::dvec3(prt::neighbourhoodRadiance(nb, q, Lbaked)));
                    // The engine split: the sky the object hides (the baked layer's), and everything it bounces (the lights' too).
                    const double dSplit = luminance(glm::dvec3(prt::neighbourhoodRadiance(nb, q, Lall) -
                                                               prt::neighbourhoodRadiance(shadowOnly, q, Lall) + prt::neighbourhoodRadiance(shadowOnly, q, Lbaked)));
                    const double bakedE = luminance(glm::dvec3(probes.irradiance(glm::vec3(p), glm::vec3(n), bakedSample)));
                    const double lights = luminance(shadowedDirect(probes, world, p, n));
                    probesOnly.push_back(alb[i] / std::numbers::pi * plainE);
                    withNb.push_back(std::max(0.0, alb[i] / std::numbers::pi * plainE + alb[i] * dAll));
                    engine.push_back(alb[i] / std::numbers::pi * (bakedE + lights));
                    engineNb.push_back(std::max(0.0, alb[i] / std::numbers::pi * (bakedE + lights) + alb[i] * dBaked));
                    engineSplit.push_back(std::max(0.0, alb[i] / std::numbers::pi * (bakedE + lights) + alb[i] * dSplit));
                }
                // Shadow fields (Zhou et al. 2005, volume/fields): the bunny's object occlusion field
                // (order 4, 16 shells) blocks the scene's distant light (sky and sun; the level's
                // lamps are indoors); no bounce. Added to the probes as the change it makes.
                const auto tf = std::chrono::steady_clock::now();
                fields::OcclusionFieldOptions fo;
                const fields::OcclusionField occluder = fields::OcclusionField::bake(imported.mesh, fo);
                const double fieldSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tf).count();
                fields::Placement pl;
                pl.rotation = pose.rotation;
                pl.translation = pose.translation;
                pl.scale = pose.scale;
                scene::Scene skyOnly = sc;
                skyOnly.lights.clear();
                const sh::RadianceSH distant = fields::distantLightSH(sc, fo.order), sky = fields::distantLightSH(skyOnly, fo.order);
                const fields::ShadowScene blocked(fo.order, {{&occluder, pl}}, {}, distant), open(fo.order, {}, {}, distant);
                const fields::ShadowScene skyBlocked(fo.order, {{&occluder, pl}}, {}, sky), skyOpen(fo.order, {}, {}, sky);
                std::vector<double> withField, engineField;
                for (std::size_t i = 0; i < pts.size(); ++i) {
                    const glm::dvec3 p = pts[i], n = nrm[i];
                    const double dE = luminance(blocked.irradiance(p, n, fields::ShadowMethod::Product) - open.irradiance(p, n, fields::ShadowMethod::Product));
                    const double dSky =
                        luminance(skyBlocked.irradiance(p, n, fields::ShadowMethod::Product) - skyOpen.irradiance(p, n, fields::ShadowMethod::Product));
                    withField.push_back(std::max(0.0, probesOnly[i] + alb[i] / std::numbers::pi * dE));
                    engineField.push_back(std::max(0.0, engine[i] + alb[i] / std::numbers::pi * dSky));
                }
                const std::vector<char> none(pts.size(), 0);
                std::printf("\nstudy_prt: the ground around the object: %zu receivers on its %.3g m plane (neighbourhood transfer %d² points, %.2f s; "
                            "occlusion field, order %d, %.2f s)\n\n",
                            pts.size(), scale * double(nb.size), nb.resolution, nbSeconds, fo.order, fieldSeconds);
                std::printf("| receiver lighting | mean error | p95 error |\n|---|---|---|\n");
                const std::pair<const char*, const std::vector<double>*> rows[] = {
                    {"probes only (the object leaves no trace)", &probesOnly},
                    {"probes + neighbourhood transfer (the sun in it)", &withNb},
                    {"baked layer + the lights with ray-traced shadows", &engine},
                    {"baked layer + neighbourhood transfer of it + the lights with ray-traced shadows", &engineNb},
                    {"baked layer + the sky it hides and all it bounces + the lights with ray-traced shadows", &engineSplit},
                    {"probes + shadow field (the sky and sun it hides, no bounce)", &withField},
                    {"baked layer + shadow field of the sky + the lights with ray-traced shadows", &engineField}};
                for (const auto& [name, values] : rows) {
                    const Errors e = errorsOf(*values, ref, none);
                    std::printf("| %s | %.1f%% | %.1f%% |\n", name, 100 * e.mean, 100 * e.p95);
                }
            }
        }
        if (!dumpPath.empty()) {
            FILE* out = std::fopen(dumpPath.c_str(), "w");
            if (!out) throw std::runtime_error("cannot write " + dumpPath);
            std::fprintf(out, "vertex,contact,reference,noise");
            for (const std::string& n : dumpNames) std::fprintf(out, ",%s", n.c_str());
            std::fprintf(out, "\n");
            for (std::size_t i = 0; i < chosen.size(); ++i) {
                std::fprintf(out, "%zu,%d,%.6g,%.6g", chosen[i], int(contact[i]), reference[i], noise[i]);
                for (const auto& d : dump) std::fprintf(out, ",%.6g", d[i]);
                std::fprintf(out, "\n");
            }
            std::fclose(out);
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "study_prt: %s\n", e.what());
        return 1;
    }
    return 0;
}
