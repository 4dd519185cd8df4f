// nimbus/prt/neighbourhood.h — neighbourhood transfer (Sloan, Kautz & Snyder 2002, §6): what a
// rigid object does to the light of a receiver plane under it — the shadow it casts and the
// light it bounces down — as a transfer vector per point of a grid on the plane, in the
// object's frame. GLM and the standard library (nimbus::prt_runtime); the precompute is
// nimbus/prt/neighbourhood_bake.h (nimbus::prt). docs/prt.md, "Neighbourhood transfer".
//
// Convention. The plane is y = planeY of the object's frame, facing +Y (a floor under an
// upright object; it turns with the object, so it suits objects that turn about their up axis
// only), a square of side `size` centred under the object, sampled at resolution² points (cell
// centres). At a point x, per unit albedo of the receiver and for the lighting L (SH in the
// object's frame, as the object's own transfer takes it), the change of the receiver's exit
// radiance is ΔL_out,c(x) = Σ_k N_k,c(x) L_k,c with
//     N_k(x) = 1/π ∫ max(ω·y, 0) (1 − V(x, ω)) [T_k(hit(x, ω)) − Y_k(ω)] dω,
// V the object's visibility from x, T(hit) the object's transfer where the ray lands (a back
// face: 0). So −Y removes the light the object blocks, T adds what its surface sends instead.
//
// Ground coupling (optional, `ground`): the other way round, what that change of the ground
// does to the object. The object's lighting L holds, in its downward directions, the ground's
// radiance without the object; a vertex whose ray leaves the object and lands on the plane at
// q within the square sees that plus ρ_g ΔL_out(q) (ρ_g the ground's albedo). Per unit ground
// albedo, the vertex's exit radiance changes by ΔL_v,c = Σ_k G_v,k,c L_k,c with
//     G_v,k = ρ_v/π ∫ max(n_v·ω, 0) V_v(ω) [q(ω) on the square] N_k(q(ω)) dω,
// V_v the object's visibility from the vertex. One exchange: the change the ground's change
// makes to the object is not sent back to the ground, nor bounced over the object.
#pragma once

#include <glm/vec3.hpp>

#include <span>
#include <vector>

namespace nimbus::prt {

struct NeighbourhoodTransfer {
    int order = 3;
    int resolution = 0;              ///< 0: none (a field without neighbourhood transfer)
    float planeY = 0.0f;             ///< the plane's height, object frame
    float centreX = 0.0f, centreZ = 0.0f;
    float size = 1.0f;               ///< the square's side [object units]
    /// Point (i, j) (x fastest), coefficient k, channel c at ((j · res + i) · n² + k) · 3 + c.
    std::vector<float> transfer;
    /// Ground coupling G, if computed (else empty): vertex v of the object, coefficient k,
    /// channel c at (v · n² + k) · 3 + c.
    std::vector<float> ground;
    int coefficientCount() const { return order * order; }
};

/// ΔL_out per unit receiver albedo at `pointObject` (object frame; its y is ignored), bilinear
/// between the grid's points, zero beyond the square; `lighting` the object-frame SH (at least
/// order² RGB).
glm::vec3 neighbourhoodRadiance(const NeighbourhoodTransfer& t, const glm::vec3& pointObject, std::span<const glm::vec3> lighting);

/// Whether `pointObject` (object frame) lies on the plane, to 2% of the square's size: a floor
/// the object stands on, whose change the neighbourhood transfer (and its ground coupling) is.
inline bool onPlane(const NeighbourhoodTransfer& t, const glm::vec3& pointObject) {
    const float d = pointObject.y - t.planeY;
    return d < 0.02f * t.size && -d < 0.02f * t.size;
}

/// N(x) itself at `pointObject`: order² RGB coefficients into `out` (at least that long),
/// bilinear as neighbourhoodRadiance, zero beyond the square. Returns false (and zeros) there.
bool neighbourhoodTransferAt(const NeighbourhoodTransfer& t, const glm::vec3& pointObject, std::span<glm::vec3> out);

/// Adds the ground coupling to each vertex's exit radiance: out_v ← max(out_v + groundAlbedo ⊙
/// Σ_k G_v,k L_k, 0) (a shadow takes away no more light than there is), with `lighting` the
/// object-frame SH (at least order² RGB; the lighting the neighbourhood transfer takes, the
/// whole of it) and `groundAlbedo` the floor's under the object. Throws InvalidArgument when
/// the transfer has no coupling or `out` has not one value a vertex.
void shadeGround(const NeighbourhoodTransfer& t, std::span<const glm::vec3> lighting, const glm::vec3& groundAlbedo, std::span<glm::vec3> out);

} // namespace nimbus::prt
