// nimbus/bake/sample.h — the bake's own reference-quality sampler of a probe field (double
// precision; the runtime library, nimbus/runtime/probe_volume.h, has the fast one). The bake
// gathers through it in every radiosity pass, and the error estimate measures through it.
//
// Thread-safety: pure functions of a const field.
#pragma once

#include <nimbus/lattice/probe_field.h>
#include <nimbus/sh/coeffs.h>

#include <glm/vec3.hpp>

namespace nimbus::bake {

struct SampleOptions {
    bool gradients = true;  ///< extrapolate each probe along its gradient
    bool leakAware = false; ///< weight probes by visibility and normal (lattice/leak_weights.h)
};

/// Radiance SH at `positionWS` by trilinear interpolation of the valid probes around it
/// (weights renormalised over the valid ones; positions outside the lattice are clamped).
/// `normalWS` (may be zero) is used by the leak-aware weights.
sh::RadianceSH sampleRadiance(const lattice::ProbeField& field, const glm::dvec3& positionWS, const glm::dvec3& normalWS,
                              const SampleOptions& options);
/// Irradiance E(positionWS, normalWS) [W/m²] from sampleRadiance().
glm::dvec3 sampleIrradiance(const lattice::ProbeField& field, const glm::dvec3& positionWS, const glm::dvec3& normalWS,
                            const SampleOptions& options);

} // namespace nimbus::bake
