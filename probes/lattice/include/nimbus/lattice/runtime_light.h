// nimbus/lattice/runtime_light.h — a light the runtime evaluates exactly (a light layer).
//
// A light marked `"bake": "runtime"` in the scene is not baked into the probes' SH. Instead
// each probe stores the light's visibility from the probe (1 lit, 0 shadowed; the visible
// fraction of the disc of a sun with an angular diameter, of a sphere or rect light's solid
// angle), and a sampler adds the light's unshadowed direct irradiance at the query point,
// exactly (intensity, cosine, 1/r², spot cone; a sphere's cap and a rectangle's polygon in
// closed form, clipped at the surface's horizon), times the visibility interpolated with the
// same weights as the SH. Its bounced light stays in the SH. The descriptions travel in the
// .nprobe file (docs/probe-format.md), so the runtime needs no scene.
//
// Units as the scene's (nimbus/scene/scene.h): metres, world space, +Y up; point and spot
// intensity [W·sr⁻¹]; a directional light's irradiance on a surface facing it [W·m⁻²]; sphere
// and rect radiance [W·sr⁻¹·m⁻²].
//
// One definition of the direct term for every sampler: the runtime library, the bake's own
// sampler (nimbus/bake/sample.h) and the error estimate all call incidentLight().
#pragma once

#include <nimbus/core/constants.h>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace nimbus::lattice {

enum class RuntimeLightType : std::uint32_t { Point = 0, Spot = 1, Directional = 2, Sphere = 3, Rect = 4 };

/// Closer than this to a point or spot light, a sampler evaluates the light as if at this
/// distance [m] (1 cm): the exact 1/r² is unbounded at the light, and nothing an engine
/// lights with probes sits inside a lamp.
inline constexpr float kRuntimeLightMinDistance = 0.01f;

struct RuntimeLight {
    RuntimeLightType type = RuntimeLightType::Point;
    std::string name;
    glm::vec3 position{0.0f};              ///< point, spot [m]; sphere: centre; rect: corner
    glm::vec3 direction{0.0f, -1.0f, 0.0f}; ///< spot axis; directional: the way light travels (unit)
    /// Point, spot [W·sr⁻¹]; directional: irradiance [W·m⁻²]; sphere, rect: radiance [W·sr⁻¹·m⁻²].
    glm::vec3 intensity{0.0f};
    float cosInner = 1.0f;                 ///< spot: full intensity where cos(angle to axis) ≥ this
    float cosOuter = 1.0f;                 ///< spot: dark where cos(angle to axis) ≤ this
    float angularRadius = 0.0f;            ///< directional: half the angular diameter [rad]; 0 = delta
    float radius = 0.0f;                   ///< sphere [m]
    glm::vec3 edgeU{0.0f}, edgeV{0.0f};    ///< rect: the sides from the corner [m]; emits towards edgeU × edgeV
    bool twoSided = false;                 ///< rect: emits from both sides
};

/// True for the lights with a size (sphere, rect): their direct light is a closed-form
/// integral over their solid angle.
inline bool isAreaLight(RuntimeLightType t) { return t == RuntimeLightType::Sphere || t == RuntimeLightType::Rect; }
/// True when any of `lights` is a sphere or rect (what version 6 of the file is for).
inline bool hasAreaLight(const std::vector<RuntimeLight>& lights) {
    return std::any_of(lights.begin(), lights.end(), [](const RuntimeLight& l) { return isAreaLight(l.type); });
}

// Note [Shadow edges]
// A blend of the corners' visibility fractions spreads a hard shadow's edge over a whole cell:
// a point in shadow between a lit and a shadowed probe gets part of the sun. So each probe
// also stores, for a point, spot or directional light, its signed distance to the edge of the
// light's shadow (ProbeField::edgeDistance): the nearest point across the light's direction
// (16 directions in the plane normal to it, stepped by 1/8 spacing and bisected to 1/512)
// whose shadow ray to the light differs [m], clamped to ± the probe's level's spacing,
// positive where the probe is lit. A distance is linear across a straight edge, so it
// interpolates where a fraction blurs: the samplers blend the corners' distances with the SH's
// weights, d, and take edgeVisibility(d, ramp) with one ramp for every level of the file
// (kShadowEdgeRamp of its finest spacing), so the visibility is continuous where levels meet.
// A light with a size (sphere, rect) keeps its blended fraction, as does every light of a file
// without the distances (before version 7). Measured on the level (docs/benchmarks.md,
// "Shadow edges"): study_dynamic's p95 37.6% → 32.9% and 40.7% → 32.9% on walks it was not
// tuned on.

/// Width of the ramp edgeVisibility() puts across an edge, in the file's finest spacings: a
/// quarter of a cell, about what the blended distance is off by where an edge is curved.
inline constexpr float kShadowEdgeRamp = 0.25f;
/// The visibility a sampler gives a point whose blended edge distance is `d` [m], across a
/// ramp `ramp` metres wide.
inline float edgeVisibility(float d, float ramp) { return std::clamp(0.5f + d / ramp, 0.0f, 1.0f); }
/// True for the lights whose visibility is sampled through their shadow-edge distance.
inline bool hasShadowEdge(RuntimeLightType t) { return !isAreaLight(t); }

/// Which part of the light a sampler returns (the bake's and the runtime's SampleOptions);
/// for a field without runtime lights both are the same.
enum class Layer : std::uint8_t {
    Total, ///< everything: the probes' SH plus each runtime light's direct light × its visibility
    Baked, ///< the probes' SH alone: everything but the runtime lights' direct light (their
           ///< bounce included), for engines that shade those lights themselves (shadowmask)
};

/// The light arriving at `position` from `light`, unshadowed: its irradiance on a surface
/// facing it [W·m⁻²] and the unit direction towards it. For a sphere or rect light: the vector
/// irradiance's length and direction (the whole light above the horizon of a surface facing it;
/// radiance SH treat the light as a delta there).
struct Incident {
    glm::vec3 irradiance{0.0f};
    glm::vec3 towards{0.0f, 1.0f, 0.0f};
};

namespace detail {

// Irradiance over radiance of a uniform sphere seen under half-angle σ (sin²σ given), its
// centre at angle θ from the normal (cos θ given), clipped at the horizon: π sin²σ cos θ where
// the whole cap is above it, else Snyder's closed form ("Area light sources for real-time
// graphics", 1996; as in Lagarde and de Rousiers 2014, "Moving Frostbite to PBR", eq. 23).
inline float sphereIrradianceFactor(float cosTheta, float sin2) {
    sin2 = std::min(sin2, 1.0f - 1e-6f); // at the surface: the limit, not a division by zero
    if (cosTheta * cosTheta >= sin2) return cosTheta > 0.0f ? float(kPi) * sin2 * cosTheta : 0.0f;
    const float sinTheta = std::sqrt(std::max(0.0f, 1.0f - cosTheta * cosTheta));
    const float x = std::sqrt(1.0f / sin2 - 1.0f);
    const float y = std::clamp(-x * cosTheta / sinTheta, -1.0f, 1.0f);
    const float sinThetaSqrtY = sinTheta * std::sqrt(1.0f - y * y);
    return std::max(0.0f, (cosTheta * std::acos(y) - x * sinThetaSqrtY) * sin2 + std::atan(sinThetaSqrtY / x));
}

// Σ Θ_i Γ̂_i over a polygon's edges (vertices relative to the receiving point): the angle each
// edge subtends times the unit normal of the plane through it and the point. Half of it, times
// the radiance, is the vector irradiance (Lambert 1760; Arvo 1995): E(n) = n · F for a polygon
// entirely above the horizon. atan2 keeps small, far lights' angles accurate in float.
inline glm::vec3 polygonEdgeSum(const glm::vec3* v, int count) {
    glm::vec3 sum(0.0f);
    for (int i = 0; i < count; ++i) {
        const glm::vec3& a = v[i];
        const glm::vec3& b = v[(i + 1) % count];
        const glm::vec3 c = glm::cross(a, b);
        const float s = glm::length(c), d = glm::dot(a, b);
        if (s > 0.0f) sum += c * (std::atan2(s, d) / s);
    }
    return sum;
}

// A rect's corners relative to `position`, and whether its emitting side faces the point.
inline bool rectCorners(const RuntimeLight& light, const glm::vec3& position, glm::vec3 out[4]) {
    const glm::vec3 o = light.position - position;
    out[0] = o;
    out[1] = o + light.edgeU;
    out[2] = o + light.edgeU + light.edgeV;
    out[3] = o + light.edgeV;
    const float side = -glm::dot(o, glm::cross(light.edgeU, light.edgeV)); // > 0: the point is on the emitting side
    return std::isfinite(side) && (light.twoSided ? side != 0.0f : side > 0.0f);
}

} // namespace detail

inline Incident incidentLight(const RuntimeLight& light, const glm::vec3& position) {
    if (light.type == RuntimeLightType::Directional) return {light.intensity, -light.direction};
    if (light.type == RuntimeLightType::Rect) { // the vector irradiance: its length and direction
        glm::vec3 v[4];
        if (!detail::rectCorners(light, position, v)) return {glm::vec3(0.0f), {0.0f, 1.0f, 0.0f}};
        glm::vec3 f = detail::polygonEdgeSum(v, 4);
        if (glm::dot(f, v[0] + v[2]) < 0.0f) f = -f; // towards the light, whatever the winding
        const float len = glm::length(f);
        if (!(len > 0.0f) || !std::isfinite(len)) return {glm::vec3(0.0f), {0.0f, 1.0f, 0.0f}};
        return {light.intensity * (0.5f * len), f / len};
    }
    const glm::vec3 d = light.position - position;
    const float len = glm::length(d);
    // At the light, or at a non-finite position: the minimum distance, straight down, so
    // that every sampler's result stays finite.
    const bool usable = len > 0.0f && len <= std::numeric_limits<float>::max();
    const float dist = usable ? std::max(len, kRuntimeLightMinDistance) : kRuntimeLightMinDistance;
    Incident in;
    in.towards = usable ? d / len : glm::vec3(0.0f, -1.0f, 0.0f);
    if (light.type == RuntimeLightType::Sphere) { // a point inside sees none of it (as the capture)
        const float sin2 = light.radius * light.radius / (dist * dist);
        in.irradiance = usable && sin2 < 1.0f ? light.intensity * (float(kPi) * sin2) : glm::vec3(0.0f);
        return in;
    }
    float scale = 1.0f / (dist * dist);
    if (light.type == RuntimeLightType::Spot) { // smoothstep in cos, as scene::Light::spotFalloff
        const float c = glm::dot(-in.towards, light.direction);
        if (c <= light.cosOuter) scale = 0.0f;
        else if (c < light.cosInner) {
            const float x = (c - light.cosOuter) / (light.cosInner - light.cosOuter);
            scale *= x * x * (3.0f - 2.0f * x);
        }
    }
    in.irradiance = light.intensity * scale;
    return in;
}

/// Unshadowed direct irradiance [W·m⁻²] from `light` on a surface at `position` with unit
/// normal `normal`. A sphere or rect light partly below the surface's horizon counts only
/// the part above it.
inline glm::vec3 directIrradiance(const RuntimeLight& light, const glm::vec3& position, const glm::vec3& normal) {
    if (light.type == RuntimeLightType::Rect) { // the polygon clipped to n · x ≥ 0, then n · F
        glm::vec3 v[4];
        if (!detail::rectCorners(light, position, v)) return glm::vec3(0.0f);
        glm::vec3 clipped[5];
        int count = 0;
        for (int i = 0; i < 4; ++i) { // Sutherland–Hodgman against one plane
            const glm::vec3& a = v[i];
            const glm::vec3& b = v[(i + 1) % 4];
            const float da = glm::dot(normal, a), db = glm::dot(normal, b);
            if (da >= 0.0f) clipped[count++] = a;
            if ((da >= 0.0f) != (db >= 0.0f)) clipped[count++] = a + (b - a) * (da / (da - db));
        }
        if (count < 3) return glm::vec3(0.0f);
        const float e = 0.5f * std::abs(glm::dot(normal, detail::polygonEdgeSum(clipped, count)));
        return std::isfinite(e) ? light.intensity * e : glm::vec3(0.0f);
    }
    if (light.type == RuntimeLightType::Sphere) { // outside it only (a point inside sees none, as the capture)
        const glm::vec3 d = light.position - position;
        const float dist2 = glm::dot(d, d);
        if (!(dist2 > light.radius * light.radius) || !std::isfinite(dist2)) return glm::vec3(0.0f);
        const float cosTheta = glm::dot(normal, d) / std::sqrt(dist2);
        return light.intensity * detail::sphereIrradianceFactor(cosTheta, light.radius * light.radius / dist2);
    }
    const Incident in = incidentLight(light, position);
    return in.irradiance * std::max(0.0f, glm::dot(normal, in.towards));
}

} // namespace nimbus::lattice
