// nimbus/prt/probe_lighting.h — a PRT object lit by a bake: the radiance SH the probe runtime
// interpolates where the object is, turned into the object's frame, dotted with its transfer.
// GLM, the SH core, the probe runtime and the standard library only (nimbus::prt_runtime):
// what an engine links, free of Embree like the probe runtime. docs/prt.md, "Lighting from
// the probes".
//
// Units and frames: the probe file's (metres, world space, +Y up, radiance in W·sr⁻¹·m⁻²);
// an object's pose maps its own frame (the .nprt file's) to the world as
// p_world = translation + scale · rotation · p_object, with a proper rotation and a uniform
// scale > 0 (a rigid object's transfer does not change with its size).
#pragma once

#include <nimbus/prt/transfer_field.h>
#include <nimbus/runtime/probe_volume.h>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include <span>
#include <vector>

namespace nimbus::prt {

struct ObjectPose {
    glm::dmat3 rotation{1.0}; ///< object to world, proper (det +1)
    double scale = 1.0;       ///< uniform, > 0
    glm::dvec3 translation{0.0};
    glm::dvec3 toWorld(const glm::dvec3& p) const { return translation + scale * (rotation * p); }
};

/// The radiance SH arriving at a world point, at `order` (order² RGB triples into `out`, world
/// frame): the probes' interpolated SH (Layer::Baked; its coefficients above the file's order
/// are zero), plus each of the file's runtime lights as a delta in its direction at the full
/// `order`, E·v·Y_k(ω) with E its unshadowed irradiance at the point and v its visibility
/// interpolated there (lightVisibility). A sun seen through a transfer of order 6 then shadows
/// at order 6, not at the probes' order. `options.layer` Baked leaves the lights out. The
/// leak-aware weights take no normal (an object's centre has none).
void probeRadianceSH(const runtime::ProbeVolume& probes, const glm::vec3& pointWS, int order, const runtime::SampleOptions& options,
                     std::span<glm::vec3> out);

struct ProbeLightingOptions {
    /// 1: the lighting at the object's centre (the centre of its bounding box), for every
    /// vertex, as Sloan 2002 shades a small object. 8: at the corners of its bounding box,
    /// blended trilinearly at each vertex by its place in the box: the gradient of the light
    /// across a large object (a character beside a lamp), for 8 lookups and 8 dot products a
    /// vertex.
    int samplePoints = 1;
    runtime::SampleOptions sample{};
};

/// The lighting of one object at one pose: object-frame SH at each sample point.
struct ObjectLighting {
    int order = 0;
    glm::vec3 boxLo{0.0f}, boxHi{0.0f};      ///< the bounding box of the vertices, object frame
    std::vector<glm::vec3> points;           ///< sample points, world frame (1 or 8; x fastest)
    std::vector<std::vector<glm::vec3>> sh;  ///< per point: order² RGB, radiance, object frame
};

/// The object's lighting at `pose`: probeRadianceSH at each sample point, rotated into the
/// object's frame (lightingInObjectFrame). Throws InvalidArgument for a field without vertices,
/// a bad pose (scale ≤ 0 or not finite, an improper or non-orthonormal rotation) or a sample
/// count other than 1 or 8.
ObjectLighting lightObject(const runtime::ProbeVolume& probes, const TransferField& field, const ObjectPose& pose,
                           const ProbeLightingOptions& options = {});
/// The same for a packed transfer (its bounding box kept from packing: no pass over the
/// vertices a frame).
ObjectLighting lightObject(const runtime::ProbeVolume& probes, const PackedTransfer& packed, const ObjectPose& pose,
                           const ProbeLightingOptions& options = {});

/// Each vertex's exit radiance [W·sr⁻¹·m⁻²] under `lighting` into `out` (at least vertexCount()
/// long): Σ_k T_k,c L_k,c, with one sample point's L, or the eight blended at the vertex.
void shade(const TransferField& field, const ObjectLighting& lighting, std::span<glm::vec3> out);
/// The same on the packed layout (Note [Packed shading]): the runtime's path; with eight points
/// each block is read once and blended in registers. Agrees with the above to float rounding.
void shade(const PackedTransfer& packed, const ObjectLighting& lighting, std::span<glm::vec3> out);

} // namespace nimbus::prt
