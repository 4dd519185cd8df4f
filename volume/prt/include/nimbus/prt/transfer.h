// nimbus/prt/transfer.h — diffuse precomputed radiance transfer for rigid objects (Sloan,
// Kautz & Snyder 2002, "Precomputed Radiance Transfer for Real-Time Rendering in Dynamic,
// Low-Frequency Lighting"), per vertex of a mesh, in the object's frame.
//
// Convention. The lighting is the SH of the radiance arriving at the object, L(ω) =
// Σ_k L_k Y_k(ω) per colour channel (nimbus's real SH, index k = l(l + 1) + m,
// nimbus/sh/basis.h), expressed in the object's frame: a world lighting rotated by the inverse
// of the object's rotation. A vertex's transfer vector maps it to the radiance the vertex
// sends out (Lambertian, the same in every direction):
//     L_out,c = Σ_k T_k,c L_k,c      [W·sr⁻¹·m⁻², T dimensionless]
// with ρ_c the vertex's albedo and n its normal:
//   * unshadowed:     T_k = ρ/π ∫ max(n·ω, 0) Y_k(ω) dω (for a sphere: ρ/π Â_l Y_k(n), the
//                     clamped cosine's SH, Â₀ = π);
//   * shadowed:       T_k = ρ/π ∫ max(n·ω, 0) V(ω) Y_k(ω) dω, V(ω) = 1 where the object does
//                     not block ω (Embree visibility rays against the object itself);
//   * interreflected: the shadowed transfer plus, bounce after bounce, the light the object
//                     sends itself: ρ/π ∫ max(n·ω, 0) (1 − V(ω)) T(hit(ω)) dω, T(hit) the
//                     transfer where the ray lands (barycentric from that triangle's
//                     vertices; a back face sends nothing), until a bounce changes no
//                     coefficient by more than the tolerance (of the largest L0 transfer)
//                     or the bounce cap is reached (reported, never silent).
// The integrals are sums over `directions` Fibonacci directions on the hemisphere about the
// vertex normal (equal solid angle 2π / N each), turned about the normal by a per-vertex
// angle drawn from the seed, so that neighbouring vertices do not share one pattern.
// Deterministic: every vertex is independent, and the bounces sum in a fixed order, so the
// same mesh, options and seed give bit-identical transfer for any thread count.
//
// The object is every mesh of the tracer's scene (its area lights, if any, are ignored as
// occluders: the tracer should hold the object alone). Vertex normals are the mesh's, or
// the area-weighted normals of its triangles where it has none; a vertex's albedo is the
// area-weighted mean of its triangles' materials' albedo (times the albedo texture at the
// vertex's texture coordinates, where a material has one).
#pragma once

#include <nimbus/prt/transfer_field.h>
#include <nimbus/scene/ray_tracer.h>

#include <cstdint>
#include <filesystem>

namespace nimbus::prt {

struct TransferOptions {
    int order = 3;                           ///< SH order n (n² coefficients), 1 to kMaxTransferOrder
    TransferKind kind = TransferKind::Shadowed;
    int directions = 1024;                   ///< per vertex, on its hemisphere: 16 to 2²⁰
    int maxBounces = 64;                     ///< interreflected: the cap (0: the shadowed transfer)
    double tolerance = 1e-4;                 ///< interreflected: a bounce's largest change, of the largest L0 transfer
    std::uint64_t seed = 1;                  ///< the per-vertex turn of the directions
};

/// The transfer of every vertex of the tracer's scene. Throws InvalidArgument for options out
/// of range (named TransferOptions::…) and for a scene with no triangle.
TransferField computeTransfer(const scene::RayTracer& object, const TransferOptions& options = {});

/// The field's mesh as a scene of one mesh in the field's own vertex and triangle numbering (a
/// hit's primitive is an index into field.triangles), with one grey material: what rays against
/// the object alone trace (nimbus prt render, the neighbourhood transfer).
scene::Scene objectScene(const TransferField& field);

/// Writes the field as a .nprt file (transfer_field.h) atomically: a temporary file in the
/// same folder, renamed; never a file the reader would refuse (FileError, nothing written).
/// Returns the file's size in bytes.
std::size_t writeTransferFile(const std::filesystem::path& path, const TransferField& field);

} // namespace nimbus::prt
