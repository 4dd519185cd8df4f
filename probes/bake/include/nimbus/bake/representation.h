// nimbus/bake/representation.h — cheaper representations of a baked field, which the target
// search (bakeToTarget, nimbus/bake/bake.h) measures against the reference beside the bake
// itself: the same probes at a lower SH order, or with the runtime lights folded into the SH.
// Neither casts a ray for the probes' own light; each is what a bake with that setting stores,
// up to what its bounces gathered (at the field's order, through the light layers).
//
// Thread-safety: pure functions of their arguments.
#pragma once

#include <nimbus/lattice/probe_field.h>
#include <nimbus/scene/ray_tracer.h>

#include <cstdint>

namespace nimbus::bake {

/// The field at SH order `order` (1 to the field's own): every level's SH, sky layer and
/// gradients truncated to their first order² coefficients. Throws InvalidArgument otherwise.
lattice::ProbeField truncatedOrder(const lattice::ProbeField& field, int order);

/// The field with its runtime lights' direct light folded into every probe's SH, as a bake
/// with no light marked `"bake": "runtime"` stores it. A point, spot or directional light adds
/// E·v·Y(ω) at the probe's capture point: its unshadowed irradiance E towards ω
/// (lattice::incidentLight) times the probe's measured visibility v (a sun's disc fraction).
/// A sphere or rect light adds its radiance over the solid angle the probe sees it in, as the
/// capture adds a baked one (cubemap::areaLightsSH, kAreaLightSamples² shadow rays a light,
/// seeded by `seed`, the level and the slot). No runtime lights, visibility or shadow-edge
/// distances remain, and no gradients: the folded light has none.
lattice::ProbeField lightsInSH(const scene::RayTracer& tracer, const lattice::ProbeField& field, std::uint64_t seed);

} // namespace nimbus::bake
