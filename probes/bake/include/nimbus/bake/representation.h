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

/// Deringing (docs/bake.md "Deringing"): directions a probe's irradiance is checked at, and
/// the least irradiance it must keep there, as a fraction of its mean (per channel). The
/// margin covers the dips between the directions: they are ~6° apart, and an irradiance, whose
/// bands above 2 the clamped cosine all but removes, curves by at most about its mean per
/// radian² near a minimum, so it dips at most ~0.3% of its mean between them (tested at 10⁵
/// random directions).
inline constexpr int kDeringDirections = 1024;
inline constexpr double kDeringMargin = 0.005;
struct DeringReport {
    std::size_t probes = 0;    ///< probes checked (every level's, with data)
    std::size_t windowed = 0;  ///< ... that needed a window
    std::size_t skipped = 0;   ///< ... with a negative mean in some channel (no window can help; left as they are)
    double largestLambda = 0.0;
};
/// Each probe whose irradiance (its SH convolved with the clamped cosine) falls below
/// kDeringMargin of its mean at some of kDeringDirections directions gets the weakest
/// heat-kernel window exp(−λ l(l+1)) that lifts it there (Sloan 2008, "Stupid SH Tricks";
/// λ bisected to 1e-3 relative), applied alike to its SH, sky layer and gradients; every other
/// probe is left bit for bit. So a sampler that blends probes with non-negative weights (the
/// trilinear and leak-aware weights; gradients' extrapolation aside) gives a non-negative
/// irradiance. Every level; deterministic on any thread count.
DeringReport dering(lattice::ProbeField& field);

} // namespace nimbus::bake
