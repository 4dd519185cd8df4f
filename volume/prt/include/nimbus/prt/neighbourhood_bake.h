// nimbus/prt/neighbourhood_bake.h — the precompute of neighbourhood transfer (the convention:
// nimbus/prt/neighbourhood.h), ray-cast with Embree (nimbus::prt).
#pragma once

#include <nimbus/prt/neighbourhood.h>
#include <nimbus/prt/transfer_field.h>

#include <cstdint>

namespace nimbus::prt {

struct NeighbourhoodOptions {
    int resolution = 32;     ///< points along each side, 2 to 1024
    double size = 0.0;       ///< the square's side [object units]; 0: four times the object's larger horizontal extent
    double planeOffset = 0.0; ///< the plane this far below the object's lowest vertex [object units], ≥ 0
    int directions = 1024;   ///< per point, on its hemisphere: 16 to 2²⁰
    std::uint64_t seed = 1;
    /// The bounce is the object's response to the lighting from above the plane only (Note
    /// [Bounce from above] in neighbourhood_bake.cpp: the ground it stands on is in its shadow).
    /// Off: to its whole lighting, as its own transfer takes it.
    bool upperLightOnly = true;
    /// Also the ground coupling (NeighbourhoodTransfer::ground): how the change on the plane
    /// changes the object's own vertices that see it, `directions` rays a vertex.
    bool groundCoupling = false;
};

/// The neighbourhood transfer of `object` (its transfer field: positions, triangles and the
/// transfer of the kind it was baked with, which the bounce uses). Deterministic; parallel over
/// points. Throws InvalidArgument for options out of range or a field without triangles.
NeighbourhoodTransfer computeNeighbourhood(const TransferField& object, const NeighbourhoodOptions& options = {});

} // namespace nimbus::prt
