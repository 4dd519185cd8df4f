// The fog render of `nimbus cloud render --scene SCENE --probes FILE` (docs/fog.md): the
// scene's media lit by a bake's probes through a camera's froxel grid, over its surfaces lit
// by the same probes, and with --reference N the error of the integrated froxels against the
// path tracer with the media in the scene.
#pragma once

#include <nimbus/core/frame.h>
#include <nimbus/runtime/froxels.h>
#include <nimbus/runtime/probe_volume.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/scene/scene.h>

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace nimbus::tools {

/// A pinhole camera's rays, pixel-centred, with a vertical field of view (as cloud::renderCloud's).
struct FogCamera {
    glm::dvec3 eye{0.0};
    ViewFrame view;
    double tanHalf = 0.0, aspect = 1.0;

    FogCamera(const glm::dvec3& eyeWS, const glm::dvec3& target, double fovDegrees, double widthOverHeight);
    /// The unit ray through screen position (u, v) in [0, 1]², v down.
    glm::dvec3 ray(double u, double v) const;
    /// Where a point lies on the screen (u, v) and its distance from the eye; false behind the eye.
    bool project(const glm::dvec3& pointWS, double& u, double& v, double& distance) const;
};

/// The scene's media lit by the probes per froxel and integrated front to back (docs/fog.md,
/// steps 1–4): `integrated` per froxel (rgb the fog's radiance from the eye to the froxel's far
/// side, a the transmittance), `extinction` per froxel, and what it cost.
struct FogFroxels {
    runtime::FroxelGrid grid;
    std::vector<glm::vec4> integrated;
    std::vector<float> extinction;
    std::size_t inMedia = 0;
    double inScatterMs = 0.0, integrateMs = 0.0;
};
/// How the fog is lit (`--fog-lighting`): Thin, by the probes as if the fog were optically thin;
/// Shadowed, with each runtime light dimmed by its transmittance through the media; Full, the
/// probes' SH also seen through the fog (Note [The probes' light through fog], fog_render.cpp).
enum class FogLighting { Thin, Shadowed, Full };
const char* fogLightingName(FogLighting lighting);
/// "thin", "shadowed" or "full"; InvalidArgument naming --fog-lighting otherwise.
FogLighting parseFogLighting(const std::string& text);

/// How far from `eye` a froxel grid must reach to hold all of the scene's media: the farthest
/// corner of their boxes (beyond it, a pixel sees the last slice's fog, all of it).
double fogFarDistance(const scene::Scene& scene, const glm::dvec3& eye);

/// `grid`'s near and far distances are used as given. `tracer` (may be null: then nothing
/// blocks the fog's view) finds how far the SH's light travels through the fog (Full).
FogFroxels fogFroxels(const scene::Scene& scene, const runtime::ProbeVolume& volume, const FogCamera& camera, const runtime::FroxelGrid& grid,
                      FogLighting lighting, const scene::RayTracer* tracer);

struct FogRenderArgs {
    std::string scene, probes, output, camera, size = "512x512", froxels = "160x90x64";
    double exposure = 1.0, nearDistance = 0.5;
    std::uint64_t reference = 0; ///< paths per checked froxel; 0: no check
    int checkFroxels = 64;       ///< froxels checked against the reference
    std::uint64_t seed = 1;
    bool json = false;
    FogLighting lighting = FogLighting::Full;
};

void runFogRender(const FogRenderArgs& args);

} // namespace nimbus::tools
