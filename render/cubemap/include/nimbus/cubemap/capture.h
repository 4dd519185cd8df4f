// nimbus/cubemap/capture.h — ray-cast cube maps at a point, the analytic SH of delta lights,
// and the radiance SH a probe sees.
//
// A capture renders a 6×R×R cube map (the face convention of nimbus/sh/cubemap.h) at a
// world-space point: per texel the RGB radiance arriving along the texel's direction, the
// hit distance (infinity on a miss) and whether the ray met a back face. Radiance at a hit
// comes from a pluggable SurfaceRadiance callback; a miss sees the environment; an area
// light (sphere, rect) shows its radiance; a back face is black (it is the inside of a
// solid). Point, spot and directional lights are invisible to texels: analyticLightsSH() adds
// them in closed form, each with one shadow ray — the SH of a delta direction, or of a
// uniform disc for a sun with an angular size.
//
// Note [Prefiltered environment]
// A texel's ray through its centre point-samples the environment, and a map with detail
// smaller than a texel aliases: the courtyard's sky (Blender's courtyard.exr) has a bright
// band 7° high beside the sun's clouds, and a 16² face's texels are 5.6° across, so a probe
// in the open read the band's power in whichever texels their centres happened to hit — 7.9%
// mean error at the bake's open points with the probe captured at the point itself, 6.0% at
// R = 32. A capture given CaptureOptions::environment (prefilterEnvironment) shows each missed
// ray the environment's solid-angle-weighted mean over its texel (or, supersampled, over its
// stratum) instead: the radiance the texel stands for in the cube map's quadrature, so that
// where nothing blocks the sky the capture's SH is the map's own projection up to the cube
// quadrature. Visibility stays per ray: a texel half behind a wall's top is still decided by
// its centre, which is what the capture resolves anyway.
//
// Determinism: supersampling jitter is seeded per texel from (seed, texel index), so a
// capture is the same whatever thread renders it.
//
// Thread-safety: all functions are reentrant; many captures may run at once on one tracer.
#pragma once

#include <nimbus/core/random.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/sh/coeffs.h>
#include <nimbus/sh/cubemap.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace nimbus::cubemap {

/// Exitant radiance [W·sr⁻¹·m⁻²] of a surface hit towards the viewer (−ray direction).
using SurfaceRadiance = std::function<glm::dvec3(const scene::Hit& hit, const glm::dvec3& towardViewer)>;

/// Le + albedo/π · E(x, n): the exitant radiance of a diffuse surface given the irradiance
/// E at its front side (what a later radiosity pass supplies).
using IrradianceAt = std::function<glm::dvec3(const glm::dvec3& positionWS, const glm::dvec3& normalWS)>;
SurfaceRadiance emissionPlusDiffuse(const scene::RayTracer& tracer, IrradianceAt irradiance);

/// Most samples per texel edge prefilterEnvironment takes (a 1024×512 map at R = 16 needs 41).
inline constexpr int kMaxPrefilterSamples = 64;
/// Per texel edge for the analytic sky, whose detail (the circumsolar glow) spans degrees.
inline constexpr int kSkyPrefilterSamples = 8;
/// Above this face resolution (texels of 0.2°) the analytic sky is point-sampled.
inline constexpr int kMaxSkyPrefilterResolution = 512;

/// `environment` prefiltered for captures of face resolution `resolution` (R × the capture's
/// supersampling): each texel its mean over N×N sub-texels weighted by their solid angles
/// (sh::cubeFromFunction), N enough to place two samples in every map pixel the texel covers
/// (an analytic sky: 8). A cube map of radiance [W·sr⁻¹·m⁻²], texels as Capture's.
/// Null for no environment or a constant one, where a point sample is already the mean, and
/// for texels finer than half the map's pixels.
/// Deterministic; costs about 6·(R·N)² environment lookups (50 ms for a 1024×512 map).
std::shared_ptr<const sh::CubeMapImage> prefilterEnvironment(const scene::Environment& environment, int resolution);

struct CaptureOptions {
    int resolution = 16;      ///< R: each face is R×R texels
    int supersample = 1;      ///< s: s×s jittered rays per texel, one per stratum, each weighted by its solid angle (stratumWeights)
    std::uint64_t seed = 0;   ///< jitter seed (unused when supersample = 1: rays go through texel centres)
    bool recordNormals = false; ///< fill Capture::normals (what capture gradients need)
    bool separateAreaLights = false; ///< fill Capture::lightRed/Green/Blue
    bool separateEnvironment = false; ///< fill Capture::skyRed/Green/Blue
    bool recordSurfaceTexels = false; ///< fill Capture::surfaceTexel
    /// When set (at resolution R × supersample), a missed ray sees its texel's (its stratum's)
    /// mean of the environment instead of a point sample: Note [Prefiltered environment].
    /// Not owned; must outlive the capture.
    const sh::CubeMapImage* environment = nullptr;
};

struct Capture {
    int resolution = 0;
    std::vector<float> red, green, blue; ///< 6R² texels, face-major, planar
    std::vector<float> distance;         ///< mean hit distance of the texel's rays [m]; +inf if all missed
    std::vector<std::uint8_t> backFace;  ///< 1 where most of the texel's rays met a back face
    std::vector<float> normals;          ///< with recordNormals: 3 per texel, the first ray's front-face normal (0 on a miss)
    std::vector<float> lightRed, lightGreen, lightBlue; ///< with separateAreaLights: the part of each texel that area lights emit
    std::vector<float> skyRed, skyGreen, skyBlue;       ///< with separateEnvironment: the part of each texel the environment gives
    /// With recordSurfaceTexels: the texel of each call of the SurfaceRadiance callback, in
    /// the order of the calls (what a bake needs to replay its hits: nimbus/bake/capture_pass.h),
    /// and the weight its value had in that texel (its stratum's: stratumWeights).
    std::vector<std::uint32_t> surfaceTexel;
    std::vector<float> surfaceWeight;
    std::uint64_t rays = 0;

    double backFaceFraction() const;
    sh::CubeMapImage interleaved() const;
};

/// The weight of each of a texel's s × s strata in its value at resolution R: the stratum's
/// solid angle over the texel's (they sum to 1), the same on every face. Texel (i, j)'s
/// stratum (a, b) — ray a·s + b of the texel, texel (i·s + b, j·s + a) of the face at R·s — is
/// entry (j·R + i)·s² + a·s + b. Equal weights would bias a capture towards the strata nearest
/// the face's corners, whose solid angles are the smallest: +2.6% on the DC of a ring sky at
/// R = 8, 2² rays a texel (Capture.PrefilteredEnvironmentIsTheMapsOwnProjection).
const std::vector<double>& stratumWeights(int resolution, int supersample);

Capture renderCubeMap(const scene::RayTracer& tracer, const glm::dvec3& pointWS, const SurfaceRadiance& surface,
                      const CaptureOptions& options);
/// The same with surfaces showing only their emission Le (pass 0 of a bake): no callback,
/// the fast path.
Capture renderCubeMap(const scene::RayTracer& tracer, const glm::dvec3& pointWS, const CaptureOptions& options);

/// Closed-form radiance SH at `pointWS` of the scene's point, spot and directional lights,
/// each tested with one shadow ray (occluders between the point and the light remove it).
/// Without `runtimeLights`, lights marked `"bake": "runtime"` are left out (the bake stores
/// their visibility instead: nimbus/lattice/runtime_light.h).
sh::RadianceSH analyticLightsSH(const scene::RayTracer& tracer, const glm::dvec3& pointWS, int order, bool runtimeLights = true);

/// Which of a scene's lights a function takes: all, those the probes bake (not marked
/// `"bake": "runtime"`), or the runtime ones alone.
enum class LightSet { All, Baked, Runtime };

/// The radiance SH at `pointWS` of the sphere and rect lights it sees directly: each light's
/// radiance integrated over its solid angle by `samplesPerAxis`² stratified samples, uniform
/// in solid angle (a sphere's cone; a rectangle's spherical rectangle, Ureña, Fajardo and King
/// 2013; a parallelogram that is not a rectangle falls back to uniform in area), each tested
/// with a shadow ray, jittered from `rng`. A small light covers a few texels of a 6×R² capture
/// and aliases (a point under a 25 cm light at R = 16 reads up to twice its irradiance from
/// one side); this converges as the samples grow, whatever R (docs/bake.md "Area lights").
/// A one-sided rect emits towards edgeU × edgeV only; a point inside a sphere light sees none.
/// `lights` selects them: every one, only those baked into the probes, or only those marked
/// `"bake": "runtime"` (what folding the runtime lights into a bake's SH adds).
sh::RadianceSH areaLightsSH(const scene::RayTracer& tracer, const glm::dvec3& pointWS, int order, int samplesPerAxis, SplitMix64& rng,
                            LightSet lights = LightSet::All);

/// The fraction of a sphere or rect light's solid angle at `pointWS` that no geometry hides,
/// from `samplesPerAxis`² stratified samples drawn as areaLightsSH draws them; 1 where the
/// point sees none of the light (behind a one-sided rect, inside a sphere): nothing shadows it.
double areaLightVisibility(const scene::RayTracer& tracer, const scene::Light& light, const glm::dvec3& pointWS, int samplesPerAxis,
                           SplitMix64& rng);

/// What a shadow ray of next-event estimation stands for: the light is seen or hidden
/// (Visibility), or seen through the scene's media, times their transmittance (ThroughMedia).
enum class ShadowRays { Visibility, ThroughMedia };

/// Irradiance E(x, n) at a point from every light of the scene by next-event estimation,
/// with shadow rays leaving along `geometricNormalWS`: delta lights exactly, a sun disc, sphere
/// and rect lights with `areaSamples` random samples each (averaged), drawn from `rng`.
/// Without `includeAreaLights`, sphere and rect lights are skipped.
/// With ShadowRays::ThroughMedia, each shadow ray also carries the transmittance of the scene's
/// media (Scene::media) up to the light, as the reference path tracer needs; the bake's
/// capture keeps the default, which ignores them.
glm::dvec3 lightIrradiance(const scene::RayTracer& tracer, const glm::dvec3& pointWS, const glm::dvec3& normalWS,
                           const glm::dvec3& geometricNormalWS, SplitMix64& rng, int areaSamples, bool includeAreaLights = true,
                           ShadowRays shadows = ShadowRays::Visibility);
/// The light a participating medium at a free-space point scatters towards the eye, per unit
/// scattering coefficient, from every light of the scene by next-event estimation (as
/// lightIrradiance(), with the Henyey–Greenstein phase p_HG(ω · v; g) in place of the cosine):
/// Σ ∫ p_HG L dω over the lights, for a view ray of direction `viewDirWS` (eye → point).
glm::dvec3 lightInScattering(const scene::RayTracer& tracer, const glm::dvec3& pointWS, const glm::dvec3& viewDirWS, double g,
                             SplitMix64& rng, int areaSamples, ShadowRays shadows = ShadowRays::Visibility);


/// The radiance SH seen at `pointWS`: the capture projected with `table` (order and
/// resolution must match), plus analyticLightsSH().
sh::RadianceSH probeRadianceSH(const scene::RayTracer& tracer, const glm::dvec3& pointWS, const SurfaceRadiance& surface,
                               const CaptureOptions& options, const sh::CubeProjection& table);
/// The same with emission-only surfaces.
sh::RadianceSH probeRadianceSH(const scene::RayTracer& tracer, const glm::dvec3& pointWS, const CaptureOptions& options,
                               const sh::CubeProjection& table);

} // namespace nimbus::cubemap
