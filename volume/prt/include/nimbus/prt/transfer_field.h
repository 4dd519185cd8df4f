// nimbus/prt/transfer_field.h — an object's per-vertex transfer vectors (the convention:
// nimbus/prt/transfer.h, docs/prt.md), its .nprt file, and shading it under a lighting.
// GLM, the SH core and the standard library only (nimbus::prt_runtime): what an engine links
// to shade PRT objects, free of Embree like the probe runtime.
#pragma once

#include <nimbus/prt/neighbourhood.h>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>
#include <glm/ext/vector_uint3.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace nimbus::prt {

enum class TransferKind : std::uint8_t { Unshadowed = 0, Shadowed = 1, Interreflected = 2 };
/// "unshadowed", "shadowed", "interreflected" (what the CLI takes).
const char* transferKindName(TransferKind kind);

/// The highest SH order a transfer is computed at and a file holds (the issue asks 3 to 6).
inline constexpr int kMaxTransferOrder = 8;

inline constexpr int kMaxLobes = 8;

/// Local, deformable PRT's zonal lobes of each vertex's transfer (nimbus/prt/lobes.h has the
/// convention, the fit and the shading); `lobes` 0 when a field has none.
struct LobeTransfer {
    int order = 3;
    int lobes = 0;
    std::vector<glm::vec3> normals; ///< rest normals (object frame), whose Frame::fromZ is each vertex's rest frame
    std::vector<glm::vec3> axes;    ///< vertex v, lobe j at v · lobes + j: unit, in the vertex's local frame
    /// Vertex v, lobe j, band l, channel c at ((v · lobes + j) · order + l) · 3 + c.
    std::vector<float> coefficients;
    std::size_t vertexCount() const { return normals.size(); }
};

struct TransferField {
    int order = 3;
    TransferKind kind = TransferKind::Shadowed;
    std::vector<glm::vec3> positions; ///< every mesh's vertices, mesh by mesh (object frame)
    std::vector<glm::vec3> normals;   ///< unit (zero for a vertex no triangle uses)
    std::vector<glm::vec3> albedo;    ///< per vertex
    /// The triangles, indices into the vertices (what a renderer of the object draws; empty in
    /// a version 1 file).
    std::vector<glm::uvec3> triangles;
    /// Vertex v, coefficient k, channel c at (v · n² + k) · 3 + c.
    std::vector<float> transfer;
    int bounces = 0;        ///< interreflected: bounces run
    bool converged = true;  ///< interreflected: the last bounce changed less than the tolerance
    double lastChange = 0.0; ///< interreflected: the last bounce's largest change, of the largest L0 transfer
    double seconds = 0.0;   ///< the precompute's (not stored in a file)
    /// Its lobes (nimbus/prt/lobes.h: fitLobes), if fitted: kept in the file when there.
    LobeTransfer lobes;
    /// Its neighbourhood transfer onto a receiver plane (nimbus/prt/neighbourhood.h), if
    /// computed (resolution > 0): kept in the file when there.
    NeighbourhoodTransfer neighbourhood;

    int coefficientCount() const { return order * order; }
    std::size_t vertexCount() const { return positions.size(); }
    const float* of(std::size_t vertex) const { return transfer.data() + vertex * std::size_t(coefficientCount()) * 3; }
};

/// The bounding box of an object's vertices (object frame); both zero without vertices.
struct VertexBounds {
    glm::vec3 lo{0.0f}, hi{0.0f};
};
VertexBounds vertexBounds(std::span<const glm::vec3> positions);

/// The transfer laid out for shading at memory speed (what an engine keeps at runtime): blocks
/// of kShadeBlock vertices, within a block coefficient-major, then channel, then vertex
/// (structure of arrays), so that a block's exit radiance is 3n² vector multiply-adds with the
/// lighting broadcast and no horizontal sums; the last block is padded with zeros.
inline constexpr std::size_t kShadeBlock = 32;
struct PackedTransfer {
    int order = 0;
    std::size_t vertices = 0;
    /// Block b, coefficient k, channel c, lane i at ((b · n² + k) · 3 + c) · kShadeBlock + i.
    std::vector<float> data;
    std::vector<glm::vec3> positions; ///< object frame (the eight-point blend's weights)
    glm::vec3 boxLo{0.0f}, boxHi{0.0f}; ///< the vertices' bounding box, object frame
    int coefficientCount() const { return order * order; }
};
PackedTransfer packTransfer(const TransferField& field);

/// The .nprt file (docs/prt.md, "File"): little-endian, checksummed. serialize throws
/// InvalidArgument for a field whose sizes disagree; parse throws FileError naming `name`
/// and the section for anything it would not have written.
std::vector<std::uint8_t> serializeTransferFile(const TransferField& field);
TransferField parseTransferFile(std::span<const std::uint8_t> bytes, const std::string& name);
/// What the exception-free reader returns: the field, or the message parseTransferFile throws.
struct TransferParseResult {
    std::optional<TransferField> field;
    std::string error;
    explicit operator bool() const { return field.has_value(); }
};
/// parseTransferFile without throwing (it is this, then a throw): builds with -fno-exceptions.
TransferParseResult tryParseTransferFile(std::span<const std::uint8_t> bytes, const std::string& name);

/// The lighting's SH in the object's frame: `world` (order² RGB coefficients, radiance in the
/// world frame) rotated by the inverse of `objectToWorld` (a proper rotation), so that
/// shading a rotated object sees the lighting turn the other way.
std::vector<glm::vec3> lightingInObjectFrame(std::span<const glm::vec3> world, const glm::dmat3& objectToWorld);

/// Each vertex's exit radiance, Σ_k T_k,c L_k,c, into `out` (at least vertexCount() long):
/// `lighting` the object-frame SH (at least the field's order², lower orders ignored beyond
/// it). The runtime's per-frame work: a dot product per vertex and channel.
void shade(const TransferField& field, std::span<const glm::vec3> lighting, std::span<glm::vec3> out);
/// The same on the packed layout: the runtime's path, vectorised (and on x86-64 compiled for
/// AVX-512 and AVX2 beside the baseline). Agrees with the above to float rounding.
void shade(const PackedTransfer& packed, std::span<const glm::vec3> lighting, std::span<glm::vec3> out);

} // namespace nimbus::prt
