// nimbus/bake/light_layers.h — stage: the light layers of a bake (runtime lights).
//
// A light marked `"bake": "runtime"` is left out of the probes' direct SH (analyticLightsSH
// and areaLightsSH without runtime lights, and the capture gradients likewise);
// each probe stores its visibility instead, and every sampler adds the light's direct light
// exactly (nimbus/lattice/runtime_light.h). Surfaces it lights still bounce that light into
// the SH in every pass, so only its direct part moves to the layer.
//
// Visibility from a probe's capture position: one shadow ray to a point or spot light or a
// delta sun (1 or 0); for a sun with an angular diameter, the fraction of kSunDiscRays
// directions spread evenly over its disc (a fixed Vogel spiral, so no noise and no seed); for a
// sphere or rect light, the visible fraction of its solid angle from kAreaVisibilitySamples²
// stratified directions (cubemap::areaLightVisibility, the same jitter at every probe).
// Probes in geometry get theirs from their neighbours with the SH (dilate.h).
//
// Thread-safety: reentrant.
#pragma once

#include <nimbus/lattice/runtime_light.h>
#include <nimbus/scene/ray_tracer.h>

#include <cstdint>
#include <vector>

namespace nimbus::bake {

/// Directions per sun disc for its visible fraction: 32 resolve the fraction to 1/32, finer
/// than the trilinear interpolation between probes resolves a penumbra.
inline constexpr int kSunDiscRays = 32;
/// Samples per axis over a sphere or rect light's solid angle for its visible fraction: 16²
/// as the capture integrates a baked area light (nimbus/bake/capture_pass.h kAreaLightSamples).
inline constexpr int kAreaVisibilitySamples = 16;

/// The runtime lights of a scene, in scene order, as a probe file describes them (a light
/// without a name is called "light N", N its index in the scene). Throws InvalidArgument
/// above kMaxRuntimeLights.
std::vector<lattice::RuntimeLight> runtimeLights(const scene::Scene& scene);

/// Visibility from `position` of each runtime light, in the order of runtimeLights(), into `out`.
void runtimeLightVisibility(const scene::RayTracer& tracer, const glm::dvec3& position, float* out);

/// Directions across a light's direction that the shadow-edge search tries, and the steps
/// along each (of 1/8 spacing, then bisected kEdgeBisections times: to 1/512 spacing).
inline constexpr int kEdgeDirections = 16;
inline constexpr int kEdgeSteps = 8;
inline constexpr int kEdgeBisections = 6;
/// Each runtime light's signed shadow-edge distance from `position` (lattice/runtime_light.h,
/// Note [Shadow edges]) [m], clamped to ± `spacing`, into `out`; 0 for sphere and rect lights.
/// Returns the shadow rays it cast.
std::uint64_t runtimeLightEdgeDistance(const scene::RayTracer& tracer, const glm::dvec3& position, double spacing, float* out);

} // namespace nimbus::bake
