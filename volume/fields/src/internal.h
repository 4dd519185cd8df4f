// Helpers shared by the AO field and the shadow fields (not installed).
#pragma once

#include <nimbus/core/atomic_file.h>
#include <nimbus/core/binary_io.h>
#include <nimbus/core/error.h>
#include <nimbus/core/sampling.h>
#include <nimbus/scene/scene.h>
#include <nimbus/sh/cubemap.h>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

namespace nimbus::fields::detail {

/// The four texels of a cube map (face resolution R, sh/cubemap.h layout, index
/// (face·R + j)·R + i) nearest a unit direction, with bilinear weights clamped at the face's
/// edges.
struct CubeTaps {
    std::array<std::size_t, 4> texel{};
    std::array<double, 4> weight{};
};
inline CubeTaps cubeBilinear(int R, const glm::dvec3& dirUnit) {
    const sh::CubeCoord cc = sh::cubeCoord(dirUnit);
    const double x = std::clamp(cc.s * R - 0.5, 0.0, double(R - 1)), y = std::clamp(cc.t * R - 0.5, 0.0, double(R - 1));
    const int i0 = std::min(int(x), R - 1), j0 = std::min(int(y), R - 1);
    const int i1 = std::min(i0 + 1, R - 1), j1 = std::min(j0 + 1, R - 1);
    const double fx = x - i0, fy = y - j0;
    const std::size_t base = std::size_t(cc.face) * std::size_t(R) * std::size_t(R);
    auto at = [&](int i, int j) { return base + std::size_t(j) * std::size_t(R) + std::size_t(i); };
    return {{at(i0, j0), at(i1, j0), at(i0, j1), at(i1, j1)}, {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy}};
}

/// The sphere about the centre of the mesh's bounding box through its farthest vertex.
/// Throws InvalidArgument (naming `who` and the mesh) for a mesh without triangles or extent.
struct BoundingSphere {
    glm::dvec3 center{0.0};
    double radius = 0.0;
};
inline BoundingSphere boundingSphere(const scene::Mesh& mesh, const std::string& who) {
    if (mesh.triangles.empty()) throw InvalidArgument(who + ": mesh '" + mesh.name + "': expected triangles, got none");
    scene::Bounds box;
    for (const glm::vec3& p : mesh.positions) box.extend(glm::dvec3(p));
    BoundingSphere s{0.5 * (box.lo + box.hi), 0.0};
    for (const glm::vec3& p : mesh.positions) s.radius = std::max(s.radius, glm::length(glm::dvec3(p) - s.center));
    if (!(s.radius > 0.0)) throw InvalidArgument(who + ": mesh '" + mesh.name + "': expected a mesh with extent, got a point");
    return s;
}

/// A scene of the mesh alone, for ray-casting its visibility.
inline scene::Scene occluderScene(const scene::Mesh& mesh) {
    scene::Scene sc;
    sc.materials.push_back(scene::Material{"occluder", glm::dvec3(0.5), glm::dvec3(0.0), nullptr, ""});
    sc.meshes.push_back(mesh);
    sc.meshes.back().materials.assign(mesh.triangles.size(), 0);
    return sc;
}

/// A field file in memory with the shared reader over it (nimbus/core/binary_io.h): its magic
/// and minimum size checked, positioned after the magic.
struct OwnedBytes {
    std::vector<std::uint8_t> bytes;
};
class FieldFileReader : private OwnedBytes, public ByteReader {
public:
    FieldFileReader(const std::filesystem::path& file, std::string_view magic, std::size_t headerBytes, const std::string& what,
                    const std::string& producer)
        : OwnedBytes{readFileBytes(file, what)}, ByteReader(OwnedBytes::bytes, file.string()) {
        if (size() < headerBytes + 8)
            fail("expected " + what + " (at least " + std::to_string(headerBytes + 8) + " bytes), got " + std::to_string(size()) + " bytes");
        requireMagic(magic, producer);
    }
};

/// Appends the checksum and writes the file atomically.
inline void commitFieldFile(const std::filesystem::path& file, ByteWriter& b) {
    b.appendChecksum();
    writeBytesAtomically(file, b.bytes());
}

} // namespace nimbus::fields::detail
