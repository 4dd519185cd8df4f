// Writes the seed corpora of the scene, fields, image, medium and PRT fuzz targets
// (fuzz_*.cpp), one folder each: valid inputs covering the formats' options, and a few cut ones.
// Usage: make_fuzz_seeds DIR   (writes DIR/scene, DIR/fields, DIR/image, DIR/medium, DIR/prt)
#include <nimbus/core/checksum.h>
#include <nimbus/fields/ao_field.h>
#include <nimbus/fields/shadow_field.h>
#include <nimbus/fields/shapes.h>
#include <nimbus/image/image.h>
#include <nimbus/prt/lobe_fit.h>
#include <nimbus/prt/neighbourhood_bake.h>
#include <nimbus/prt/transfer.h>
#include <nimbus/scene/ray_tracer.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace {
std::vector<std::uint8_t> slurp(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void put(const std::filesystem::path& p, const std::vector<std::uint8_t>& bytes) {
    std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}
template <typename T>
void append(std::vector<std::uint8_t>& b, T v) {
    std::uint8_t raw[sizeof(T)];
    std::memcpy(raw, &v, sizeof(T));
    b.insert(b.end(), raw, raw + sizeof(T));
}
} // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: make_fuzz_seeds DIR\n");
        return 2;
    }
    const std::filesystem::path dir = argv[1];
    for (const char* sub : {"scene", "fields", "image", "medium", "prt"}) std::filesystem::create_directories(dir / sub);
    int count = 0;

    // Scenes: every light and environment type, transforms, textures, probe volumes, media.
    const std::string base = R"("format": "nimbus-scene", "version": 1,
        "materials": {"w": {"albedo": [0.5, 0.5, 0.5]}, "e": {"albedo": [0.2, 0.2, 0.2], "emission": [1, 2, 3]},
                      "t": {"albedo_texture": "tex.png"}},
        "meshes": [{"name": "m", "file": "mesh.obj", "material": "w", "material_map": {"x": "e"},
                    "transform": {"translate": [1, 0, 0], "rotate": {"axis": [0, 1, 0], "degrees": 30}, "scale": [-1, 2, 1]}}],)";
    const std::string rest[] = {
        R"("lights": [{"type": "point", "position": [0, 1, 0], "intensity": [1, 1, 1]},
                      {"type": "spot", "position": [0, 2, 0], "direction": [0, -1, 0], "intensity": [5, 5, 5], "outer_degrees": 30, "inner_degrees": 10},
                      {"type": "directional", "direction": [0, -1, 0.2], "irradiance": [3, 3, 3], "angular_diameter_degrees": 0.5},
                      {"type": "sphere", "center": [0, 3, 0], "radius": 0.2, "radiance": [4, 4, 4]},
                      {"type": "rect", "corner": [0, 2, 0], "edge_u": [1, 0, 0], "edge_v": [0, 0, 1], "radiance": [2, 2, 2]}],
           "environment": {"type": "constant", "radiance": [0.1, 0.1, 0.1]}, "probe_volumes": [{"min": [-1, 0, -1], "max": [1, 1, 1]}])",
        R"("environment": {"type": "image", "file": "sky.pfm", "layout": "latlong", "rotation_degrees": 45, "flip": true, "scale": 2})",
        R"("environment": {"type": "sky", "sun_direction": [0.3, 1, 0.2], "zenith_radiance": [1, 1, 1], "ground_radiance": [0.1, 0.1, 0.1]})",
        R"("environment": {"type": "none"}, "lights": [])",
        R"("environment": {"type": "constant", "radiance": [1, 1, 1]},
           "media": [{"name": "haze", "type": "homogeneous", "min": [-1, 0, -1], "max": [1, 2, 1], "density": 0.05, "albedo": 0.9, "g": 0.5},
                     {"type": "homogeneous", "min": [0, 0, 0], "max": [3, 1, 1], "density": 2, "albedo": [1, 0.5, 0]}])",
        R"("environment": {"type": "constant", "radiance": [1, 1, 1]},
           "media": [{"name": "cloud", "type": "vdb", "file": "fog.vdb", "grid": "density", "density_scale": 2, "albedo": 0.8, "g": 0.3,
                      "transform": {"translate": [0, 1, 0], "rotate": {"axis": [1, 1, 0], "degrees": 20}, "scale": [1, 2, 1]}},
                     {"type": "vdb", "file": "fog.vdb", "albedo": [0.9, 0.9, 1]}])",
    };
    for (const std::string& r : rest) {
        const std::string text = "{" + base + r + "}";
        put(dir / "scene" / ("seed" + std::to_string(count++) + ".json"), std::vector<std::uint8_t>(text.begin(), text.end()));
    }

    // Fields: a small AO field and a small shadow field of a sphere, and cut copies.
    const nimbus::scene::Mesh sphere = nimbus::fields::sphereMesh(glm::dvec3(0.0), 1.0, 1);
    nimbus::fields::AoFieldOptions ao;
    ao.resolution = 2, ao.radialSamples = 3, ao.rays = 16;
    nimbus::fields::AoField::bake(sphere, ao).write(dir / "fields" / "ao.naof");
    nimbus::fields::OcclusionFieldOptions so;
    so.shells = 2, so.resolution = 2, so.order = 2, so.rays = 16;
    nimbus::fields::OcclusionField::bake(sphere, so).write(dir / "fields" / "shadow.nsof");
    for (const char* f : {"ao.naof", "shadow.nsof"}) {
        const auto bytes = slurp(dir / "fields" / f);
        for (const std::size_t cut : {std::size_t(8), std::size_t(40), bytes.size() / 2})
            put(dir / "fields" / (std::string("cut") + std::to_string(cut) + f), std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + std::ptrdiff_t(cut)));
    }

    // Images: each extension's selector byte, then a small lat-long, cross and angular map.
    const char* exts[] = {".pfm", ".hdr", ".png", ".exr"};
    const std::pair<int, int> sizes[] = {{8, 4}, {8, 6}, {4, 4}};
    for (int e = 0; e < 4; ++e)
        for (const auto& [w, h] : sizes) {
            nimbus::image::Image img(w, h);
            for (std::size_t i = 0; i < img.rgb.size(); ++i) img.rgb[i] = float(i % 5) * 0.3f;
            const auto tmp = dir / "image" / (std::string("tmp") + exts[e]);
            nimbus::image::writeImage(tmp, img);
            std::vector<std::uint8_t> bytes{std::uint8_t(e)};
            const auto file = slurp(tmp);
            bytes.insert(bytes.end(), file.begin(), file.end());
            std::filesystem::remove(tmp);
            put(dir / "image" / ("seed" + std::to_string(count++)), bytes);
        }

    // Media in fuzz_medium's encoding: transform (scale xyz, translation xyz, flags), then
    // records (x, y, z as int16, value, kind: 0 mod 4 fills a box).
    const float transforms[][7] = {{0.5f, 0.5f, 0.5f, 0, 0, 0, 0}, {1, 2, 1, 3, 0, 0, 0}, {0.1f, 0.1f, 0.1f, -1, 2, 5, 1}};
    for (const auto& t : transforms) {
        std::vector<std::uint8_t> b;
        for (int i = 0; i < 6; ++i) append(b, t[i]);
        append(b, std::uint8_t(t[6]));
        for (int k = 0; k < 5; ++k) {
            append(b, std::int16_t(k)), append(b, std::int16_t(2 * k)), append(b, std::int16_t(-k));
            append(b, float(0.25 * k));
            append(b, std::uint8_t(k));
        }
        put(dir / "medium" / ("seed" + std::to_string(count++)), b);
    }
    // PRT transfer files: each kind and orders 1, 3 and 6 of a small sphere (3 and 6 with a
    // neighbourhood transfer, 6 with LDPRT lobes too), a version 1 file (no triangles), and cut
    // copies.
    {
        nimbus::scene::Scene object;
        object.materials.push_back(nimbus::scene::Material{"object", glm::dvec3(0.6), glm::dvec3(0.0), nullptr, ""});
        object.meshes.push_back(nimbus::fields::sphereMesh(glm::dvec3(0.0), 1.0, 0));
        object.meshes.back().materials.assign(object.meshes.back().triangles.size(), 0);
        const nimbus::scene::RayTracer tracer(object);
        const std::pair<int, nimbus::prt::TransferKind> runs[] = {{1, nimbus::prt::TransferKind::Unshadowed},
                                                                   {3, nimbus::prt::TransferKind::Shadowed},
                                                                   {6, nimbus::prt::TransferKind::Interreflected}};
        for (const auto& [order, kind] : runs) {
            nimbus::prt::TransferOptions o;
            o.order = order;
            o.kind = kind;
            o.directions = 16;
            nimbus::prt::TransferField field = nimbus::prt::computeTransfer(tracer, o);
            if (order == 6) field.lobes = nimbus::prt::fitLobes(field, 2); // a lobe section
            if (order >= 3) { // a neighbourhood section (after the lobes at order 6)
                nimbus::prt::NeighbourhoodOptions no;
                no.resolution = 3;
                no.directions = 16;
                no.groundCoupling = order == 6; // and its ground coupling
                field.neighbourhood = nimbus::prt::computeNeighbourhood(field, no);
            }
            const std::vector<std::uint8_t> bytes = nimbus::prt::serializeTransferFile(field);
            put(dir / "prt" / ("order" + std::to_string(order) + ".nprt"), bytes);
            for (const std::size_t cut : {std::size_t(8), std::size_t(56), bytes.size() / 2})
                put(dir / "prt" / ("cut" + std::to_string(cut) + "order" + std::to_string(order) + ".nprt"),
                    std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + std::ptrdiff_t(cut)));
            count += 4;
            if (order == 3) { // version 1: the 48-byte header, no triangle section
                nimbus::prt::TransferField f = nimbus::prt::parseTransferFile(bytes, "seed");
                const std::size_t triangleBytes = 12 * f.triangles.size(), vertexBytes = 36 * f.vertexCount();
                std::vector<std::uint8_t> v1(bytes.begin(), bytes.begin() + 48);
                v1[8] = 1;
                v1[12] = 48;
                v1.insert(v1.end(), bytes.begin() + 56, bytes.begin() + 56 + std::ptrdiff_t(vertexBytes));
                v1.insert(v1.end(), bytes.begin() + 56 + std::ptrdiff_t(vertexBytes + triangleBytes), bytes.end() - 8);
                const std::uint64_t sum = nimbus::fnv1a64(v1.data(), v1.size());
                for (int i = 0; i < 8; ++i) v1.push_back(std::uint8_t(sum >> (8 * i)));
                put(dir / "prt" / "version1.nprt", v1);
                ++count;
            }
        }
    }
    std::printf("make_fuzz_seeds: wrote %d seeds to %s\n", count + 8, dir.string().c_str());
    return 0;
}
