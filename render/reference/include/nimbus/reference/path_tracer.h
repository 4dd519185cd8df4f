// nimbus/reference/path_tracer.h — the slow, unbiased Monte Carlo reference every fast path
// in nimbus is measured against.
//
// A unidirectional path tracer over the Lambertian scene model: next-event estimation for
// every light (point, spot, directional — with its angular disc — sphere and rect), emission
// of emissive surfaces and the environment counted where a path meets them, Russian roulette
// after `rouletteDepth` bounces (survival = the path throughput's largest channel, capped at
// 0.95, so the estimator stays unbiased). Back faces are black absorbers, as in the cube-map
// capture. Sphere and rect lights are sampled explicitly, so a bounce ray that meets one adds
// nothing (no energy is counted twice); a camera ray (bounce 0) sees its radiance.
//
// Participating media (Scene::media, homogeneous boxes) take part unless options.media is
// false: a path's free flights are drawn from their exact optical depth, collisions scatter
// with the medium's albedo and Henyey–Greenstein phase, and every shadow ray carries their
// transmittance. mediumRadiance() integrates a view ray's in-scattering (a froxel's).
//
// Estimates come with their own standard errors (the sample standard deviation of the
// per-sample contributions over √N). Samples run in blocks of kBlockSize on TBB, each block
// seeded with streamSeed(seed, block); per-block sums are reduced in block order, so the
// result is bit-identical for any thread count.
//
// Thread-safety: functions are reentrant.
#pragma once

#include <nimbus/scene/ray_tracer.h>
#include <nimbus/sh/coeffs.h>

#include <cstdint>
#include <vector>

namespace nimbus::reference {

struct ReferenceOptions {
    std::uint64_t samples = 1 << 16;
    std::uint64_t seed = 1;
    /// Bounces after the first hit that may still gather light: 0 = direct emission and
    /// direct lighting only; negative = unlimited (ended by Russian roulette).
    int maxBounces = -1;
    int rouletteDepth = 3;
    /// Model the scene's participating media (Scene::media): free flights, scattering with their
    /// phase, and shadow rays through them. false ignores them, as the probe bake does (its
    /// error estimate measures what it models).
    bool media = true;
};

inline constexpr std::uint64_t kBlockSize = 256;

/// A Monte Carlo estimate of radiance SH: the mean and the standard error of each coefficient.
struct RadianceSHEstimate {
    sh::RadianceSH mean;
    std::vector<glm::dvec3> standardError; ///< per coefficient
    std::uint64_t samples = 0;
};

/// Radiance SH at a free-space point: directions uniform on the sphere, each estimated by
/// one path; c_i = 4π · mean(L(ω) Y_i(ω)).
RadianceSHEstimate radianceSH(const scene::RayTracer& tracer, const glm::dvec3& pointWS, int order,
                              const ReferenceOptions& options);

struct IrradianceEstimate {
    glm::dvec3 mean{0.0};
    glm::dvec3 standardError{0.0};
    std::uint64_t samples = 0;
};

/// Irradiance E(x, n) = ∫ L(x, ω) max(0, n·ω) dω at a surface or free-space point, by
/// cosine-weighted directions (E = π · mean L) plus next-event estimation of the lights at
/// x itself (so delta lights are included).
IrradianceEstimate irradiance(const scene::RayTracer& tracer, const glm::dvec3& pointWS, const glm::dvec3& normalWS,
                              const ReferenceOptions& options);

/// What a participating medium at a free-space point scatters towards the eye, per unit
/// scattering coefficient [W·m⁻²·sr⁻¹]: S(x, v) = ∫ p_HG(ω · v; g) L(x, ω) dω for a view ray
/// of unit direction `viewDirWS` (eye → x) and the Henyey–Greenstein phase of asymmetry g
/// (−1 < g < 1). The medium is optically thin: it scatters the light reaching x without
/// changing it (a fog's single scattering). Lights by next-event estimation weighted by the
/// phase (delta lights included), everything else through directions drawn from the phase.
IrradianceEstimate inScattering(const scene::RayTracer& tracer, const glm::dvec3& pointWS, const glm::dvec3& viewDirWS, double g,
                                const ReferenceOptions& options);

/// What the scene's media scatter towards an eye along a view ray, up to `distance` [m]
/// (a froxel's far side, or infinity), with the transmittance over that stretch:
///   L_m = ∫₀^distance T(t) σ_s(x(t)) S(x(t), v) dt,  T(t) = e^{−τ(t)},
/// where S is the full in-scattered radiance of inScattering() with each medium's own phase,
/// through the media (multiple scattering, shadows through fog). Light from beyond `distance`
/// is not included: the radiance reaching the eye is L_m + T · L(beyond). Collisions are
/// drawn from T σ_t on [0, distance], so thin fog costs no more samples than thick.
struct MediumEstimate : IrradianceEstimate {
    double transmittance = 1.0; ///< e^{−τ(distance)}, exact
};
MediumEstimate mediumRadiance(const scene::RayTracer& tracer, const glm::dvec3& eyeWS, const glm::dvec3& viewDirWS, double distance,
                              const ReferenceOptions& options);

} // namespace nimbus::reference
