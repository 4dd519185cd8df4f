// `nimbus prt bake MESH|SCENE.json -o OUT.nprt [--order N] [--transfer unshadowed|shadowed|interreflected]
//      [--lobes K] [--neighbourhood RES [--ground]] [--directions N] [--bounces N] [--tolerance T]
//      [--albedo R,G,B | --mesh NAME…] [--seed N] [--threads N] [--json]`
// `nimbus prt render SCENE --probes FILE.nprobe --object OUT.nprt --path x,y,z[;x,y,z…]
//      -o IMAGE [--frames N] [--scale S] [--spin DEG] [--points 1|8] [--shading prt|plain]
//      [--size WxH] [--camera …] [--exposure E] [--threads N] [--json]`
// Precomputed radiance transfer of a rigid object (nimbus::prt, docs/prt.md): each vertex's
// transfer vector in the mesh's own frame (a scene's frame, with its materials' albedo, when
// the object is a scene JSON), written as a .nprt file; and the object moved along
// a path through a bake, lit by its probes, ray-cast into frames.
#include "commands.h"

#include <nimbus/core/binary_io.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/core/frame.h>
#include <nimbus/image/image.h>
#include <nimbus/prt/lobe_fit.h>
#include <nimbus/prt/neighbourhood_bake.h>
#include <nimbus/prt/probe_lighting.h>
#include <nimbus/prt/transfer.h>
#include <nimbus/runtime/probe_volume.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/scene/scene.h>
#include <nimbus/sh/rotation.h>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>
#include <nlohmann/json.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

namespace nimbus::tools {

namespace {

struct PrtBakeArgs {
    std::string mesh, output, transfer = "shadowed", albedo = "0.8,0.8,0.8";
    std::vector<std::string> meshNames; ///< --mesh: of a scene JSON, the meshes that are the object
    bool albedoGiven = false;
    bool ground = false; ///< --ground: the neighbourhood's ground coupling too
    int order = 3, directions = 1024, bounces = 64, threads = 0, lobes = 0, neighbourhood = 0;
    double tolerance = 1e-4, neighbourhoodSize = 0.0;
    std::uint64_t seed = 1;
    bool json = false;
};

const FlagNames kPrtFlags = {{"TransferOptions::order", "--order"},
                             {"TransferOptions::directions", "--directions"},
                             {"TransferOptions::maxBounces", "--bounces"},
                             {"TransferOptions::tolerance", "--tolerance"}};

bool isSceneFile(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return ext == ".json";
}

// The object whose transfer `prt bake` computes, with its albedo: a scene JSON's meshes (all,
// or those --mesh names) with the scene's materials, in the scene's frame; or a mesh file in
// its own frame with the one material --albedo gives.
scene::Scene objectForTransfer(const PrtBakeArgs& a) {
    scene::Scene sc;
    if (isSceneFile(a.mesh)) {
        if (a.albedoGiven) throw InvalidArgument("--albedo: " + a.mesh + " is a scene: its materials give the object's albedo (drop --albedo, or edit the materials)");
        sc = scene::loadScene(a.mesh, scene::SceneUse::Geometry);
        if (!a.meshNames.empty()) { // every mesh a --mesh names, in the scene's order
            for (const std::string& name : a.meshNames)
                if (std::none_of(sc.meshes.begin(), sc.meshes.end(), [&](const scene::Mesh& m) { return m.name == name; })) {
                    std::string names;
                    for (const scene::Mesh& m : sc.meshes) names += (names.empty() ? "" : ", ") + m.name;
                    throw InvalidArgument("--mesh: " + a.mesh + " has no mesh named '" + name + "' (it has: " + (names.empty() ? "none" : names) + ")");
                }
            std::erase_if(sc.meshes, [&](const scene::Mesh& m) { return std::find(a.meshNames.begin(), a.meshNames.end(), m.name) == a.meshNames.end(); });
        }
        if (sc.meshes.empty()) throw FileError(a.mesh + ": /meshes: expected the object's meshes, got none");
        sc.lights.clear(); // the object alone: its area lights are not part of it
        return sc;
    }
    if (!a.meshNames.empty()) throw InvalidArgument("--mesh: selects meshes of a scene JSON; " + a.mesh + " is a mesh file");
    const glm::dvec3 albedo = parsePoint(a.albedo, "--albedo");
    for (int c = 0; c < 3; ++c)
        if (!(albedo[c] >= 0.0 && albedo[c] < 1.0)) throw InvalidArgument("--albedo: expected each channel in [0, 1), got '" + a.albedo + "'");
    scene::Material m;
    m.name = "object";
    m.albedo = albedo;
    sc.materials.push_back(m);
    scene::ImportedMesh imported = scene::importMesh(a.mesh, glm::dmat4(1.0));
    imported.mesh.materials.assign(imported.mesh.triangles.size(), 0);
    sc.meshes.push_back(std::move(imported.mesh));
    return sc;
}

void bakeTransfer(const PrtBakeArgs& a) {
    AtomicOutputSet outputs; // checked before any work
    outputs.addInput(a.mesh);
    const std::filesystem::path out = outputs.add(a.output, "--output");
    const auto limit = threadLimit(a.threads);
    if (a.lobes < 0 || a.lobes > prt::kMaxLobes) throw InvalidArgument("--lobes: expected 0 (none) to " + std::to_string(prt::kMaxLobes) + ", got " + std::to_string(a.lobes));
    if (a.neighbourhood != 0 && (a.neighbourhood < 2 || a.neighbourhood > 1024))
        throw InvalidArgument("--neighbourhood: expected 0 (none) or 2 to 1024 points a side, got " + std::to_string(a.neighbourhood));
    if (!(a.neighbourhoodSize >= 0.0 && a.neighbourhoodSize < 1e7))
        throw InvalidArgument("--neighbourhood-size: expected a length >= 0 (0: four times the object's width)");
    if (a.ground && a.neighbourhood == 0) throw InvalidArgument("--ground: couples the object to its neighbourhood plane; give --neighbourhood RES too");
    const scene::Scene sc = objectForTransfer(a);
    const scene::RayTracer tracer(sc);
    prt::TransferOptions o;
    o.order = a.order;
    o.kind = a.transfer == "unshadowed" ? prt::TransferKind::Unshadowed : a.transfer == "interreflected" ? prt::TransferKind::Interreflected : prt::TransferKind::Shadowed;
    o.directions = a.directions;
    o.maxBounces = a.bounces;
    o.tolerance = a.tolerance;
    o.seed = a.seed;
    prt::TransferField f = prt::computeTransfer(tracer, o);
    prt::LobeFitReport lobes;
    if (a.lobes > 0) f.lobes = prt::fitLobes(f, a.lobes, &lobes);
    double neighbourhoodSeconds = 0.0;
    if (a.neighbourhood > 0) {
        const auto t0 = std::chrono::steady_clock::now();
        prt::NeighbourhoodOptions no;
        no.resolution = a.neighbourhood;
        no.size = a.neighbourhoodSize;
        no.directions = a.directions;
        no.seed = a.seed;
        no.groundCoupling = a.ground;
        f.neighbourhood = prt::computeNeighbourhood(f, no);
        neighbourhoodSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    std::size_t bytes = 0;
    outputs.write(out, [&](const std::filesystem::path& p) { bytes = prt::writeTransferFile(p, f); });
    outputs.commitAll();
    const bool interreflected = o.kind == prt::TransferKind::Interreflected;
    if (a.json) {
        nlohmann::json j{{"mesh", a.mesh},        {"output", a.output},          {"order", f.order},
                         {"transfer", prt::transferKindName(f.kind)}, {"vertices", f.vertexCount()}, {"triangles", f.triangles.size()},
                         {"directions", o.directions}, {"seconds", f.seconds},   {"bytes", bytes},
                         {"bytes_per_vertex", f.vertexCount() ? double(bytes) / double(f.vertexCount()) : 0.0}};
        if (interreflected)
            j["interreflection"] = {{"bounces", f.bounces}, {"converged", f.converged}, {"last_change", f.lastChange}, {"tolerance", o.tolerance}, {"cap", o.maxBounces}};
        if (a.lobes > 0)
            j["lobes"] = {{"count", a.lobes}, {"fit_error_mean", lobes.meanError}, {"fit_error_p95", lobes.p95Error}, {"fit_error_max", lobes.maxError},
                          {"seconds", lobes.seconds}};
        if (a.neighbourhood > 0)
            j["neighbourhood"] = {{"resolution", f.neighbourhood.resolution}, {"size", f.neighbourhood.size}, {"plane_y", f.neighbourhood.planeY},
                                  {"ground", !f.neighbourhood.ground.empty()}, {"seconds", neighbourhoodSeconds}};
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("prt: %s: %zu vertices, %zu triangles; %s transfer at order %d, %d directions a vertex: %.2f s\n", a.mesh.c_str(), f.vertexCount(),
                    f.triangles.size(), prt::transferKindName(f.kind), f.order, o.directions, f.seconds);
        if (interreflected)
            std::printf("prt: interreflection: %d bounces, %s (last change %.2e of the largest L0 transfer, tolerance %.2e)\n", f.bounces,
                        f.converged ? "converged" : "stopped at the --bounces cap", f.lastChange, o.tolerance);
        if (a.lobes > 0)
            std::printf("prt: %d zonal lobes a vertex (LDPRT): fit error %.2f%% mean, %.2f%% p95, %.2f%% max of the transfer, %.2f s\n", a.lobes,
                        100 * lobes.meanError, 100 * lobes.p95Error, 100 * lobes.maxError, lobes.seconds);
        if (a.neighbourhood > 0)
            std::printf("prt: neighbourhood transfer on %d x %d points of a %.4g-wide plane at y = %.4g%s: %.2f s\n", f.neighbourhood.resolution,
                        f.neighbourhood.resolution, double(f.neighbourhood.size), double(f.neighbourhood.planeY),
                        f.neighbourhood.ground.empty() ? "" : ", with its ground coupling", neighbourhoodSeconds);
        std::printf("prt: %zu bytes -> %s\n", bytes, a.output.c_str());
    }
    if (interreflected && !f.converged)
        std::fprintf(stderr, "nimbus prt bake: warning: the interreflection stopped at --bounces %d before converging (last change %.2e > %.2e)\n",
                     o.maxBounces, f.lastChange, o.tolerance);
}

struct PrtRenderArgs {
    std::string scene, probes, object, path, output, camera, size = "480x320", shading = "prt";
    int frames = 0, points = 1, threads = 0;
    double scale = 1.0, spin = 0.0, exposure = 0.0;
    bool json = false;
};

// `--path x,y,z[;x,y,z…]`: the waypoints the object's centre passes, in order.
std::vector<glm::dvec3> parsePath(const std::string& text) {
    std::vector<glm::dvec3> points;
    std::size_t start = 0;
    while (start <= text.size()) {
        const std::size_t end = std::min(text.find(';', start), text.size());
        points.push_back(parsePoint(text.substr(start, end - start), "--path: point " + std::to_string(points.size() + 1), 1e6));
        start = end + 1;
    }
    return points;
}

// The point a fraction `s` of the way along the polyline through `points`, by length.
glm::dvec3 alongPath(const std::vector<glm::dvec3>& points, double s) {
    double total = 0.0;
    for (std::size_t i = 1; i < points.size(); ++i) total += glm::length(points[i] - points[i - 1]);
    double left = s * total;
    for (std::size_t i = 1; i < points.size(); ++i) {
        const double len = glm::length(points[i] - points[i - 1]);
        if (left <= len && len > 0.0) return points[i - 1] + (left / len) * (points[i] - points[i - 1]);
        left -= len;
    }
    return points.back();
}

// Renders frames of a PRT object moving through a bake: the scene's surfaces shaded by the
// probe runtime (albedo / π × irradiance, as the viewer does), the object by its transfer
// under the probes' lighting (or, with --shading plain, by the probes' irradiance at each
// vertex normal: what a dynamic object gets without PRT), its vertices' radiance
// interpolated over its triangles. With a neighbourhood transfer in the file, the floor under
// the object takes its shadow and bounce (and, with its ground coupling, the object's vertices
// see that floor's change while it stands on it); the object shadows nothing else.
void renderPrt(const PrtRenderArgs& a) {
    const auto [w, h] = parseImageSize(a.size);
    const std::vector<glm::dvec3> path = parsePath(a.path);
    const int frames = a.frames > 0 ? a.frames : int(path.size());
    if (a.frames < 0 || frames > 100000) throw InvalidArgument("--frames: expected 1 to 100000 (0: one a path point), got " + std::to_string(a.frames));
    if (!(a.scale > 0.0 && a.scale < 1e6)) throw InvalidArgument("--scale: expected a factor > 0, got " + formatNumber(a.scale));
    if (!std::isfinite(a.spin)) throw InvalidArgument("--spin: expected degrees");
    if (!(a.exposure >= 0.0 && a.exposure <= 1e30)) throw InvalidArgument("--exposure: expected a finite factor >= 0 (0: automatic), got " + formatNumber(a.exposure));
    AtomicOutputSet outputs; // every frame's file checked before any work
    outputs.addInput(a.scene);
    outputs.addInput(a.probes);
    outputs.addInput(a.object);
    std::vector<std::filesystem::path> frameFiles;
    for (int f = 0; f < frames; ++f) frameFiles.push_back(outputs.add(frameName(a.output, f, frames), "--output"));
    const auto limit = threadLimit(a.threads);

    const scene::Scene sc = scene::loadScene(a.scene);
    const runtime::ProbeVolume probes = runtime::ProbeVolume::load(a.probes);
    const prt::TransferField field = prt::parseTransferFile(readFileBytes(a.object, "a PRT transfer file"), a.object);
    if (field.triangles.empty()) throw FileError(a.object + ": triangles: expected the object's triangles (a version 2 file; rebake it with nimbus prt bake)");
    const scene::RayTracer tracer(sc);
    // The object in its own frame, traced with rays carried into it: one BVH for every frame.
    const scene::Scene objectScene = prt::objectScene(field);
    const scene::RayTracer objectTracer(objectScene);
    const prt::PackedTransfer packed = prt::packTransfer(field); // the layout an engine shades from
    const glm::dvec3 lo(packed.boxLo), hi(packed.boxHi);
    const glm::dvec3 centre = 0.5 * (lo + hi);
    const double radius = 0.5 * a.scale * glm::length(hi - lo);

    // Camera: given, or looking at the path's middle from above one side.
    scene::Bounds pathBox;
    for (const glm::dvec3& p : path) pathBox.extend(p);
    glm::dvec3 target = 0.5 * (pathBox.lo + pathBox.hi);
    const double reach = 0.5 * glm::length(pathBox.hi - pathBox.lo) + radius;
    glm::dvec3 eye = target + 2.5 * std::max(reach, 1e-3) * glm::normalize(glm::dvec3(1.0, 0.6, 1.0));
    double fov = 45.0;
    parseCamera(a.camera, eye, target, fov);
    const ViewFrame view = lookAt(eye, target, "--camera");
    const double tanHalf = std::tan(0.5 * fov * std::numbers::pi / 180.0), aspect = double(w) / h;
    const std::size_t pixels = std::size_t(w) * std::size_t(h);
    std::vector<scene::Ray> rays(pixels), objectRays(pixels);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double u = (2.0 * (x + 0.5) / w - 1.0) * tanHalf * aspect, v = (1.0 - 2.0 * (y + 0.5) / h) * tanHalf;
            scene::Ray& r = rays[std::size_t(y) * std::size_t(w) + std::size_t(x)];
            r.origin = glm::vec3(eye);
            r.direction = glm::vec3(glm::normalize(view.forward + u * view.right + v * view.up));
        }
    std::vector<scene::HitRecord> hits(pixels), objectHits(pixels);
    tracer.intersect(rays, hits); // the scene does not move

    prt::ProbeLightingOptions lo8;
    lo8.samplePoints = a.points;
    const bool plain = a.shading == "plain";
    const glm::dvec3 spinAxis(0.0, 1.0, 0.0);
    std::vector<glm::vec3> radiance(field.vertexCount());
    std::vector<std::vector<float>> soa(plain ? 9 : 0, std::vector<float>(field.vertexCount())); // positions, normals, irradiance
    double exposure = a.exposure;
    const std::string ext = std::filesystem::path(a.output).extension().string();
    const bool lowRange = ext == ".png" || ext == ".PNG";
    if (exposure == 0.0 && !lowRange) exposure = 1.0;
    nlohmann::json report = nlohmann::json::array();
    auto ms = [](auto d) { return 1e3 * std::chrono::duration<double>(d).count(); };
    for (int f = 0; f < frames; ++f) {
        const double s = frames == 1 ? 0.0 : double(f) / double(frames - 1);
        prt::ObjectPose pose;
        pose.rotation = sh::rotationAboutAxis(spinAxis, a.spin * std::numbers::pi / 180.0 * s);
        pose.scale = a.scale;
        const glm::dvec3 where = alongPath(path, s);
        pose.translation = where - a.scale * (pose.rotation * centre);
        // The per-frame work an engine does: the lighting, then a dot product a vertex.
        const auto t0 = std::chrono::steady_clock::now();
        if (plain) { // the runtime's batch irradiance at the placed vertices and normals
            for (std::size_t v = 0; v < field.vertexCount(); ++v) {
                const glm::vec3 p(pose.toWorld(glm::dvec3(field.positions[v]))), n(pose.rotation * glm::dvec3(field.normals[v]));
                for (int k = 0; k < 3; ++k) {
                    soa[std::size_t(k)][v] = p[k];
                    soa[std::size_t(3 + k)][v] = n[k];
                }
            }
            probes.irradianceBatch(soa[0], soa[1], soa[2], soa[3], soa[4], soa[5], soa[6], soa[7], soa[8]);
            for (std::size_t v = 0; v < field.vertexCount(); ++v)
                radiance[v] = field.albedo[v] / float(kPi) * glm::vec3(soa[6][v], soa[7][v], soa[8][v]);
        }
        const prt::ObjectLighting lighting = plain ? prt::ObjectLighting{} : prt::lightObject(probes, packed, pose, lo8);
        // The neighbourhood transfer takes the lighting at the object's centre.
        const bool neighbourhood = !plain && field.neighbourhood.resolution > 0;
        std::vector<glm::vec3> centreLighting;
        if (neighbourhood) {
            prt::ProbeLightingOptions one = lo8;
            one.samplePoints = 1;
            centreLighting = lighting.sh.size() == 1 ? lighting.sh.front() : prt::lightObject(probes, packed, pose, one).sh.front();
        }
        const auto t1 = std::chrono::steady_clock::now();
        if (!plain) prt::shade(packed, lighting, radiance);
        bool groundCoupled = false;
        if (neighbourhood && !field.neighbourhood.ground.empty()) {
            // Standing on a floor at its receiver plane (the surface under its centre, facing
            // up, at the plane's height): its vertices see their shadow and bounce on it.
            const prt::NeighbourhoodTransfer& nb = field.neighbourhood;
            scene::Ray down;
            down.origin = glm::vec3(pose.toWorld(centre));
            down.direction = glm::vec3(0.0f, -1.0f, 0.0f);
            const scene::Hit floor = tracer.intersect(down);
            if (floor.hit() && floor.kind == scene::HitKind::Surface && floor.frontFace && floor.geometricNormal.y > 0.9) {
                groundCoupled = prt::onPlane(nb, glm::vec3(glm::transpose(pose.rotation) * (floor.position - pose.translation) / a.scale));
                if (groundCoupled) prt::shadeGround(nb, centreLighting, glm::vec3(tracer.albedo(floor)), radiance);
            }
        }
        const auto t2 = std::chrono::steady_clock::now();
        // The camera rays carried into the object's frame: o' = Rᵀ(o − t)/s, d' = Rᵀd (unit),
        // so that a hit at t' there is s·t' along the ray in the world.
        const glm::dmat3 toObject = glm::transpose(pose.rotation);
        for (std::size_t k = 0; k < pixels; ++k) {
            objectRays[k].origin = glm::vec3(toObject * (glm::dvec3(rays[k].origin) - pose.translation) / a.scale);
            objectRays[k].direction = glm::vec3(toObject * glm::dvec3(rays[k].direction));
        }
        objectTracer.intersect(objectRays, objectHits);
        const auto t3 = std::chrono::steady_clock::now();
        image::Image img(w, h);
        tbb::parallel_for(tbb::blocked_range<int>(0, h, 4), [&](const tbb::blocked_range<int>& rows) {
            for (int y = rows.begin(); y < rows.end(); ++y)
                for (int x = 0; x < w; ++x) {
                    const std::size_t k = std::size_t(y) * std::size_t(w) + std::size_t(x);
                    const glm::dvec3 d(rays[k].direction);
                    const double tObject = objectHits[k].hit() ? a.scale * double(objectHits[k].t) : 1e300;
                    const double tScene = hits[k].hit() ? double(hits[k].t) : 1e300;
                    glm::dvec3 c(0.0);
                    if (tObject < tScene) {
                        const scene::HitRecord& r = objectHits[k];
                        const glm::uvec3 tri = field.triangles[r.primitive];
                        const double u = double(r.u), v = double(r.v);
                        c = (1.0 - u - v) * glm::dvec3(radiance[tri.x]) + u * glm::dvec3(radiance[tri.y]) + v * glm::dvec3(radiance[tri.z]);
                    } else if (hits[k].hit()) {
                        const scene::Hit hit = tracer.resolve(rays[k], hits[k]);
                        if (hit.kind == scene::HitKind::AreaLight) {
                            c = hit.frontFace ? sc.lights[hit.light].radiance : glm::dvec3(0.0);
                        } else {
                            glm::dvec3 n = hit.shadingNormal;
                            if (glm::dot(n, d) > 0.0) n = -n;
                            const glm::dvec3 albedo = tracer.albedo(hit);
                            c = albedo / kPi * glm::dvec3(probes.irradiance(glm::vec3(hit.position), glm::vec3(n))) +
                                (hit.frontFace ? sc.materials[hit.material].emission : glm::dvec3(0.0));
                            if (neighbourhood) { // a floor at the object's receiver plane: its shadow and bounce
                                const glm::dvec3 q = toObject * (hit.position - pose.translation) / a.scale, m = toObject * n;
                                const prt::NeighbourhoodTransfer& nb = field.neighbourhood;
                                if (m.y > 0.9 && prt::onPlane(nb, glm::vec3(q)))
                                    c = glm::max(c + albedo * glm::dvec3(prt::neighbourhoodRadiance(nb, glm::vec3(q), centreLighting)), glm::dvec3(0.0));
                            }
                        }
                    } else {
                        c = sc.environment.eval(d);
                    }
                    for (int ch = 0; ch < 3; ++ch) img.rgb[3 * k + std::size_t(ch)] = float(c[ch]);
                }
        });
        const auto t4 = std::chrono::steady_clock::now();
        if (exposure == 0.0) { // automatic: the first frame's 95th percentile of luminance maps to 0.8
            std::vector<float> lum(pixels);
            for (std::size_t k = 0; k < pixels; ++k) lum[k] = 0.2126f * img.rgb[3 * k] + 0.7152f * img.rgb[3 * k + 1] + 0.0722f * img.rgb[3 * k + 2];
            std::nth_element(lum.begin(), lum.begin() + std::ptrdiff_t(0.95 * double(pixels - 1)), lum.end());
            const float p95 = lum[std::size_t(0.95 * double(pixels - 1))];
            exposure = p95 > 0.0f && std::isfinite(p95) ? 0.8 / double(p95) : 1.0;
        }
        if (exposure != 1.0)
            for (float& v : img.rgb) v *= float(exposure);
        outputs.write(frameFiles[std::size_t(f)], [&](const std::filesystem::path& p) { image::writeImage(p, img); });
        const double lightingMs = ms(t1 - t0), shadeMs = ms(t2 - t1);
        report.push_back({{"frame", f},
                          {"position", {where.x, where.y, where.z}},
                          {"lighting_ms", lightingMs},
                          {"shade_ms", shadeMs},
                          {"ground_coupling", groundCoupled},
                          {"object_ms", lightingMs + shadeMs},
                          {"trace_ms", ms(t3 - t2)},
                          {"pixels_ms", ms(t4 - t3)},
                          {"output", frameName(a.output, f, frames)}});
        if (!a.json)
            std::printf("frame %d at (%.3g, %.3g, %.3g): object %.3f ms (lighting %.3f, shade %.3f), trace %.1f ms, pixels %.1f ms -> %s\n", f, where.x, where.y,
                        where.z, lightingMs + shadeMs, lightingMs, shadeMs, ms(t3 - t2), ms(t4 - t3), frameName(a.output, f, frames).c_str());
    }
    outputs.commitAll();
    if (a.json) {
        std::printf("%s\n", nlohmann::json{{"object", a.object},
                                           {"vertices", field.vertexCount()},
                                           {"triangles", field.triangles.size()},
                                           {"order", field.order},
                                           {"transfer", prt::transferKindName(field.kind)},
                                           {"shading", a.shading},
                                           {"sample_points", a.points},
                                           {"probe_order", probes.order()},
                                           {"runtime_lights", probes.runtimeLights().size()},
                                           {"exposure", exposure},
                                           {"frames", report}}
                                .dump(2)
                                .c_str());
    } else {
        std::printf("prt: %s: %zu vertices, %s transfer at order %d (%s shading, %d sample point%s), through %s (order %d, %zu runtime lights)\n",
                    a.object.c_str(), field.vertexCount(), prt::transferKindName(field.kind), field.order, a.shading.c_str(), a.points,
                    a.points == 1 ? "" : "s", a.probes.c_str(), probes.order(), probes.runtimeLights().size());
    }
}

} // namespace

void addPrtCommand(CLI::App& app) {
    CLI::App* cmd = app.add_subcommand("prt", "Precomputed radiance transfer of rigid dynamic objects");
    cmd->require_subcommand(1);
    auto ba = std::make_shared<PrtBakeArgs>();
    CLI::App* bake = cmd->add_subcommand("bake", "Precompute the per-vertex transfer of a mesh (in its own frame) into a .nprt file");
    bake->add_option("mesh", ba->mesh,
                     "Object: a mesh (any format Assimp reads: OBJ, PLY, OFF, glTF, ...), or a scene JSON whose meshes and materials it is")
        ->required();
    bake->add_option("--mesh", ba->meshNames, "Of a scene JSON: the mesh (by name) that is the object; repeat for several (default: all)");
    bake->add_option("-o,--output", ba->output, "Output transfer file (.nprt)")->required();
    bake->add_option("--order", ba->order, "SH order, 1 to 8 (3 to 6 usual)")->capture_default_str();
    bake->add_option("--transfer", ba->transfer, "unshadowed, shadowed (the object's own shadows) or interreflected (and its bounces)")
        ->capture_default_str()
        ->check(CLI::IsMember({"unshadowed", "shadowed", "interreflected"}));
    bake->add_option("--lobes", ba->lobes, "Also fit K zonal lobes a vertex for deformable shading (LDPRT), 1 to 8 (0: none)")->capture_default_str();
    bake->add_option("--neighbourhood", ba->neighbourhood, "Also the neighbourhood transfer onto a plane under the object, RES x RES points (0: none)")
        ->capture_default_str();
    bake->add_option("--neighbourhood-size", ba->neighbourhoodSize, "The neighbourhood plane's side in the mesh's units (0: four times its width)")
        ->capture_default_str();
    bake->add_flag("--ground", ba->ground,
                   "With --neighbourhood: also how the object's shadow and bounce on that plane light the object's own vertices that see it (its contact)");
    bake->add_option("--directions", ba->directions, "Directions a vertex (its hemisphere), 16 to 1048576")->capture_default_str();
    bake->add_option("--bounces", ba->bounces, "interreflected: the bounce cap (a warning when it stops the bake)")->capture_default_str();
    bake->add_option("--tolerance", ba->tolerance, "interreflected: a bounce's largest change, of the largest L0 transfer, that ends it")->capture_default_str();
    CLI::Option* albedo =
        bake->add_option("--albedo", ba->albedo, "Of a mesh file: its diffuse albedo, R,G,B each in [0, 1) (a scene's materials give their own)")
            ->capture_default_str();
    bake->add_option("--seed", ba->seed, "Seed of the per-vertex turn of the directions")->capture_default_str();
    bake->add_option("--threads", ba->threads, "Worker threads (0: all cores)")->capture_default_str();
    bake->add_flag("--json", ba->json, "Print the report as JSON");
    bake->callback([ba, albedo] {
        ba->albedoGiven = albedo->count() > 0;
        withFlagNames(kPrtFlags, [&] { bakeTransfer(*ba); });
    });

    auto ra = std::make_shared<PrtRenderArgs>();
    CLI::App* ren = cmd->add_subcommand("render", "Move a PRT object along a path through a bake, lit by its probes, into frames");
    ren->add_option("scene", ra->scene, "Scene JSON the probes were baked from (its surfaces, shaded by the probes, and its environment)")->required();
    ren->add_option("--probes", ra->probes, "The bake (.nprobe) that lights the object and the scene")->required();
    ren->add_option("--object", ra->object, "The object's transfer (.nprt, from nimbus prt bake)")->required();
    ren->add_option("--path", ra->path, "Waypoints of the object's centre, x,y,z;x,y,z;... [m]; the frames go along it at even steps")->required();
    ren->add_option("-o,--output", ra->output, "Output image (.exr, .hdr, .pfm, .png); with several frames NAME_0000.EXT ...")->required();
    ren->add_option("--frames", ra->frames, "Frames (0: one a waypoint)")->capture_default_str();
    ren->add_option("--scale", ra->scale, "The object's size: metres per unit of its file")->capture_default_str();
    ren->add_option("--spin", ra->spin, "Degrees the object turns about +Y from the first frame to the last")->capture_default_str();
    ren->add_option("--points", ra->points, "Lighting lookups: 1 (the object's centre) or 8 (its box's corners, blended per vertex)")
        ->capture_default_str()
        ->check(CLI::IsMember({1, 8}));
    ren->add_option("--shading", ra->shading, "prt (the transfer) or plain (the probes' irradiance at each vertex normal, no self-shadowing)")
        ->capture_default_str()
        ->check(CLI::IsMember({"prt", "plain"}));
    ren->add_option("--size", ra->size, "Image size WxH")->capture_default_str();
    ren->add_option("--camera", ra->camera, "eye_x,eye_y,eye_z,target_x,target_y,target_z[,fov_degrees] (default: the path's middle from above)");
    ren->add_option("--exposure", ra->exposure, "Multiplies the image (0: 1 for HDR formats, for .png 0.8 over the first frame's 95th percentile)")
        ->capture_default_str();
    ren->add_option("--threads", ra->threads, "Worker threads (0: all cores)")->capture_default_str();
    ren->add_flag("--json", ra->json, R"(Print {"frames": [{"lighting_ms", "shade_ms", "object_ms", "trace_ms", "pixels_ms", ...}], ...})");
    ren->callback([ra] { renderPrt(*ra); });
}

} // namespace nimbus::tools
