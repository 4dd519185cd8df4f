// nimbus/cloud/render.h — ray-marching a relit cloud, and the delta-tracking reference.
//
// The medium is continuous: σ_t and the scattered radiance J are trilinear between voxel
// centres (J premultiplied by σ_t, so the cloud's edges do not darken) and zero outside the
// box. A camera ray gathers emission–absorption, L = ∫ Tr σ_t J ds + Tr_total · background.
#pragma once

#include <nimbus/cloud/medium.h>
#include <nimbus/sh/coeffs.h>
#include <nimbus/sh/image_view.h>

#include <cstdint>
#include <optional>
#include <vector>

namespace nimbus::cloud {

struct Camera {
    glm::dvec3 eye{0.0, 0.0, 10.0};
    glm::dvec3 target{0.0};
    double fovDegrees = 40.0; ///< vertical
    int width = 512, height = 512;
};

/// The default lighting: a sky of radiance (0.3, 0.4, 0.6) and a sun disc (0.53°) of
/// irradiance (5, 4.8, 4.4) at 40° elevation (builtInSun()), as radiance SH of `order`;
/// without the sun if `withSun` is false.
sh::RadianceSH builtInSky(int order, bool withSun = true);

/// Looks at the medium's centre from the +Z side and a little above, framing the whole box.
Camera defaultCamera(const Medium& medium, int width, int height);

struct MarchOptions {
    double stepVoxels = 0.5; ///< march step in voxels
    /// Skip bricks of 8³ voxels with no extinction (the same image, bit for bit: Note [Empty
    /// space] in render.cpp). The march also stops once the transmittance is below 1e-4.
    bool skipEmpty = true;
};

/// A distant light of zero extent: irradiance [W/m²] on a plane facing it, arriving from the
/// unit `direction` (towards the light).
struct DeltaSun {
    glm::dvec3 direction{0.0, 1.0, 0.0};
    glm::dvec3 irradiance{0.0};
};

/// The sun of builtInSky(), as a delta light (its disc is 0.53° across).
DeltaSun builtInSun();
/// A delta sun as radiance SH of `order`: E Y_k(ω_sun).
sh::RadianceSH sunSH(const DeltaSun& sun, int order);

/// The sun of a lat-long environment (nimbus/sh/image_view.h), if it has one: the pixels within
/// kSunCone of the brightest (by luminance) that are at least kSunPeakShare as bright, as a
/// delta light at their luminance-weighted mean direction with their summed irradiance
/// (Σ L dω), when that is at least kSunShare of the whole map's Σ L dω in luminance; else
/// nullopt (an overcast sky, light from many sources). The map is left as it is: its SH carries
/// the sun too, and the render corrects only its single scattering.
inline constexpr double kSunCone = 0.0873;    ///< 5° [rad]: a disc of 0.53° and its blooming
inline constexpr double kSunPeakShare = 0.1;
inline constexpr double kSunShare = 0.05;
std::optional<DeltaSun> findSun(const sh::RgbImageView& latLong);

// Note [Forward scattering]
// The transfer is diffuse: the similarity relation (effectiveMedium()) turns a
// Henyey–Greenstein medium into an isotropic one, σ_t' = σ_t (1 − a g), a' = a (1 − g)/(1 − a g),
// that keeps the multiple scattering but scatters the sun isotropically: real clouds (g ≈ 0.85)
// scatter it forward, the silver lining, and far less back. The similarity's single scattering
// of the sun, ∫ Tr' σ_s' e^{−τ'_sun} ds / 4π, weighs its paths by e^{−τ'} = e^{−τ} e^{a g τ}
// (τ' = τ (1 − a g) over both legs): the light that the similarity relation counts as
// unscattered is the truly unscattered light, e^{−τ}, plus light it has scattered forward. For
// the first share the exact phase is known, so the render corrects it (in the spirit of the TMS
// correction of Nakajima & Tanaka 1988, restricted to the truly unscattered paths):
//     L = ∫ Tr' σ_t' J ds + E ∫ Tr σ_s e^{−τ_sun} ds · (p_HG(ω_sun · d) − (1 − g)/4π)
// with Tr, σ_s and τ_sun the true medium's (σ_t = σ_t' / (1 − a g)), d the camera ray's
// direction (so the phase is constant along a ray) and E the sun's irradiance. In an optically
// thin medium this is the exact single scattering; at g = 0 the correction vanishes. Light
// scattered forward and then towards the eye keeps the similarity relation's isotropic phase:
// that is what remains (docs/cloud.md, "Forward scattering"). τ_sun is interpolated as
// extinction-weighted optical depth, not as transmittance: e^{−τ} is then exact where τ is
// linear across a thick voxel.
struct SunScattering {
    DeltaSun sun;
    double g = 0.0;               ///< Henyey–Greenstein asymmetry
    double albedo = 0.0;          ///< σ_s / σ_t of the true medium
    double extinctionScale = 1.0; ///< σ_t / σ_t' (true over the rendered medium's)
    std::vector<float> opticalDepth; ///< τ_sun per voxel of the rendered medium's box
};

/// Renders width × height linear RGB (row 0 at the top). `radiance` holds J (3 floats per
/// voxel of the dense box, from relight()); `background` (may be null) is the radiance SH
/// seen behind the cloud, clamped at zero; `sun` (may be null, from sunScattering()) corrects
/// the single scattering of a sun that is part of the lighting `radiance` was relit with
/// (Note [Forward scattering]). A pixel the correction would take below zero is clamped.
std::vector<float> renderCloud(const Medium& medium, const std::vector<float>& radiance, const sh::RadianceSH* background,
                               const Camera& camera, const MarchOptions& options = {}, const SunScattering* sun = nullptr);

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
