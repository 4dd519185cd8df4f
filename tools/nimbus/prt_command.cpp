// `nimbus prt bake MESH -o OUT.nprt [--order N] [--transfer unshadowed|shadowed|interreflected]
//      [--directions N] [--bounces N] [--tolerance T] [--albedo R,G,B] [--seed N]
//      [--threads N] [--json]`
// Precomputed radiance transfer of a rigid object (nimbus::prt, docs/prt.md): each vertex's
// transfer vector in the mesh's own frame, written as a .nprt file.
#include "commands.h"

#include <nimbus/core/error.h>
#include <nimbus/prt/transfer.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/scene/scene.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <memory>
#include <string>

namespace nimbus::tools {

namespace {

struct PrtBakeArgs {
    std::string mesh, output, transfer = "shadowed", albedo = "0.8,0.8,0.8";
    int order = 3, directions = 1024, bounces = 64, threads = 0;
    double tolerance = 1e-4;
    std::uint64_t seed = 1;
    bool json = false;
};

const FlagNames kPrtFlags = {{"TransferOptions::order", "--order"},
                             {"TransferOptions::directions", "--directions"},
                             {"TransferOptions::maxBounces", "--bounces"},
                             {"TransferOptions::tolerance", "--tolerance"}};

void bakeTransfer(const PrtBakeArgs& a) {
    AtomicOutputSet outputs; // checked before any work
    outputs.addInput(a.mesh);
    const std::filesystem::path out = outputs.add(a.output, "--output");
    const auto limit = threadLimit(a.threads);
    const glm::dvec3 albedo = parsePoint(a.albedo, "--albedo");
    for (int c = 0; c < 3; ++c)
        if (!(albedo[c] >= 0.0 && albedo[c] < 1.0)) throw InvalidArgument("--albedo: expected each channel in [0, 1), got '" + a.albedo + "'");
    scene::Scene sc;
    scene::Material m;
    m.name = "object";
    m.albedo = albedo;
    sc.materials.push_back(m);
    scene::ImportedMesh imported = scene::importMesh(a.mesh, glm::dmat4(1.0));
    imported.mesh.materials.assign(imported.mesh.triangles.size(), 0);
    sc.meshes.push_back(std::move(imported.mesh));
    const scene::RayTracer tracer(sc);
    prt::TransferOptions o;
    o.order = a.order;
    o.kind = a.transfer == "unshadowed" ? prt::TransferKind::Unshadowed : a.transfer == "interreflected" ? prt::TransferKind::Interreflected : prt::TransferKind::Shadowed;
    o.directions = a.directions;
    o.maxBounces = a.bounces;
    o.tolerance = a.tolerance;
    o.seed = a.seed;
    const prt::TransferField f = prt::computeTransfer(tracer, o);
    std::size_t bytes = 0;
    outputs.write(out, [&](const std::filesystem::path& p) { bytes = prt::writeTransferFile(p, f); });
    outputs.commitAll();
    const bool interreflected = o.kind == prt::TransferKind::Interreflected;
    if (a.json) {
        nlohmann::json j{{"mesh", a.mesh},        {"output", a.output},          {"order", f.order},
                         {"transfer", prt::transferKindName(f.kind)}, {"vertices", f.vertexCount()}, {"triangles", sc.meshes[0].triangles.size()},
                         {"directions", o.directions}, {"seconds", f.seconds},   {"bytes", bytes},
                         {"bytes_per_vertex", f.vertexCount() ? double(bytes) / double(f.vertexCount()) : 0.0}};
        if (interreflected)
            j["interreflection"] = {{"bounces", f.bounces}, {"converged", f.converged}, {"last_change", f.lastChange}, {"tolerance", o.tolerance}, {"cap", o.maxBounces}};
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("prt: %s: %zu vertices, %zu triangles; %s transfer at order %d, %d directions a vertex: %.2f s\n", a.mesh.c_str(), f.vertexCount(),
                    sc.meshes[0].triangles.size(), prt::transferKindName(f.kind), f.order, o.directions, f.seconds);
        if (interreflected)
            std::printf("prt: interreflection: %d bounces, %s (last change %.2e of the largest L0 transfer, tolerance %.2e)\n", f.bounces,
                        f.converged ? "converged" : "stopped at the --bounces cap", f.lastChange, o.tolerance);
        std::printf("prt: %zu bytes -> %s\n", bytes, a.output.c_str());
    }
    if (interreflected && !f.converged)
        std::fprintf(stderr, "nimbus prt bake: warning: the interreflection stopped at --bounces %d before converging (last change %.2e > %.2e)\n",
                     o.maxBounces, f.lastChange, o.tolerance);
}

} // namespace

void addPrtCommand(CLI::App& app) {
    CLI::App* cmd = app.add_subcommand("prt", "Precomputed radiance transfer of rigid dynamic objects");
    cmd->require_subcommand(1);
    auto ba = std::make_shared<PrtBakeArgs>();
    CLI::App* bake = cmd->add_subcommand("bake", "Precompute the per-vertex transfer of a mesh (in its own frame) into a .nprt file");
    bake->add_option("mesh", ba->mesh, "Object mesh (any format Assimp reads: OBJ, PLY, OFF, glTF, ...)")->required();
    bake->add_option("-o,--output", ba->output, "Output transfer file (.nprt)")->required();
    bake->add_option("--order", ba->order, "SH order, 1 to 8 (3 to 6 usual)")->capture_default_str();
    bake->add_option("--transfer", ba->transfer, "unshadowed, shadowed (the object's own shadows) or interreflected (and its bounces)")
        ->capture_default_str()
        ->check(CLI::IsMember({"unshadowed", "shadowed", "interreflected"}));
    bake->add_option("--directions", ba->directions, "Directions a vertex (its hemisphere), 16 to 1048576")->capture_default_str();
    bake->add_option("--bounces", ba->bounces, "interreflected: the bounce cap (a warning when it stops the bake)")->capture_default_str();
    bake->add_option("--tolerance", ba->tolerance, "interreflected: a bounce's largest change, of the largest L0 transfer, that ends it")->capture_default_str();
    bake->add_option("--albedo", ba->albedo, "The object's diffuse albedo, R,G,B each in [0, 1)")->capture_default_str();
    bake->add_option("--seed", ba->seed, "Seed of the per-vertex turn of the directions")->capture_default_str();
    bake->add_option("--threads", ba->threads, "Worker threads (0: all cores)")->capture_default_str();
    bake->add_flag("--json", ba->json, "Print the report as JSON");
    bake->callback([ba] { withFlagNames(kPrtFlags, [&] { bakeTransfer(*ba); }); });
}

} // namespace nimbus::tools
