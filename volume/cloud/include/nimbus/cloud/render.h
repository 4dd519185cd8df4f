// nimbus/cloud/render.h — ray-marching a relit cloud, and the delta-tracking reference.
//
// The medium is continuous: σ_t and the scattered radiance J are trilinear between voxel
// centres (J premultiplied by σ_t, so the cloud's edges do not darken) and zero outside the
// box. A camera ray gathers emission–absorption, L = ∫ Tr σ_t J ds + Tr_total · background.
#pragma once

#include <nimbus/cloud/medium.h>
#include <nimbus/sh/coeffs.h>

#include <cstdint>
#include <vector>

namespace nimbus::cloud {

struct Camera {
    glm::dvec3 eye{0.0, 0.0, 10.0};
    glm::dvec3 target{0.0};
    double fovDegrees = 40.0; ///< vertical
    int width = 512, height = 512;
};

/// The default lighting: a sky of radiance (0.3, 0.4, 0.6) and a sun disc (0.53°) of
/// irradiance (5, 4.8, 4.4) at 40° elevation, as radiance SH of `order`.
sh::RadianceSH builtInSky(int order);

/// Looks at the medium's centre from the +Z side and a little above, framing the whole box.
Camera defaultCamera(const Medium& medium, int width, int height);

struct MarchOptions {
    double stepVoxels = 0.5; ///< march step in voxels
    /// Skip bricks of 8³ voxels with no extinction (the same image, bit for bit: Note [Empty
    /// space] in render.cpp). The march also stops once the transmittance is below 1e-4.
    bool skipEmpty = true;
};

/// Renders width × height linear RGB (row 0 at the top). `radiance` holds J (3 floats per
/// voxel of the dense box, from relight()); `background` (may be null) is the radiance SH
/// seen behind the cloud, clamped at zero.
std::vector<float> renderCloud(const Medium& medium, const std::vector<float>& radiance, const sh::RadianceSH* background,
                               const Camera& camera, const MarchOptions& options = {});

struct ScatterEstimate {
    glm::dvec3 mean{0.0};
    glm::dvec3 standardError{0.0};
};

/// Brute-force reference for J(x) under distant lighting (radiance SH `lighting`, evaluated
/// as is, without clamping, to match what the transfer integrates): uniform directions,
/// delta tracking against the box's majorant, isotropic scattering with survival
/// probability = albedo, up to `maxScatterings` further scatterings (−1: unlimited; paths end
/// by absorption). The medium is taken through effectiveMedium() as the transfer is.
/// Deterministic for a seed, whatever the thread count.
ScatterEstimate referenceScattered(const Medium& medium, const glm::dvec3& pointWS, const sh::RadianceSH& lighting,
                                   std::uint64_t samples, std::uint64_t seed, int maxScatterings = -1);

/// Brute-force reference for what a camera sees of the cloud: the radiance the medium
/// scatters towards `origin` along the ray origin + t·dir (t ≥ 0), background excluded —
/// delta tracking to the first collision, then the same random walk as referenceScattered().
/// renderCloud() without `background` estimates the same quantity.
ScatterEstimate referenceRadiance(const Medium& medium, const glm::dvec3& origin, const glm::dvec3& dir, const sh::RadianceSH& lighting,
                                  std::uint64_t samples, std::uint64_t seed);

/// A distant light of zero extent: irradiance [W/m²] on a plane facing it, arriving from the
/// unit `direction` (towards the light).
struct DeltaSun {
    glm::dvec3 direction{0.0, 1.0, 0.0};
    glm::dvec3 irradiance{0.0};
};

/// The reference for forward scattering: what a camera ray sees of the medium as it is, with
/// its Henyey–Greenstein phase (medium.g, not the similarity relation), lit by the distant
/// radiance SH `sky` (as referenceScattered() evaluates it) and a delta `sun`. Delta tracking
/// with survival = albedo; at each collision the sun's contribution by next-event estimation
/// (the phase at the scattering angle and the ratio-tracked transmittance towards the sun),
/// then a direction drawn from the phase. The background and the sun seen directly are
/// excluded. Deterministic for a seed, whatever the thread count.
ScatterEstimate referenceRadianceHG(const Medium& medium, const glm::dvec3& origin, const glm::dvec3& dir, const sh::RadianceSH& sky,
                                    const DeltaSun& sun, std::uint64_t samples, std::uint64_t seed);

/// The ray o + t d, t ≥ 0, inside the medium's box (voxel centres ± half a voxel): [t0, t1].
bool clipToMedium(const Medium& medium, const glm::dvec3& origin, const glm::dvec3& dir, double& t0, double& t1);

/// σ_t at a world point, trilinear (zero outside the box).
double extinctionAt(const Medium& medium, const glm::dvec3& pointWS);

} // namespace nimbus::cloud
