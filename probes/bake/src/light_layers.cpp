// Stage: runtime lights' descriptions and per-probe visibility (nimbus/bake/light_layers.h).
#include <nimbus/bake/light_layers.h>

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/limits.h>
#include <nimbus/core/random.h>
#include <nimbus/cubemap/capture.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <limits>

namespace nimbus::bake {

namespace {

// Whether the centre of delta light `l` (a point or spot light's position, a sun's direction)
// is unoccluded from `q`: one shadow ray. At a point or spot light itself nothing is between.
bool centreVisible(const scene::RayTracer& tracer, const scene::Light& l, const glm::dvec3& q) {
    if (l.type == scene::LightType::Directional)
        return !tracer.occluded(scene::Ray{glm::vec3(q), glm::vec3(-glm::normalize(l.direction)), 0.0f, std::numeric_limits<float>::infinity()});
    const glm::dvec3 d = l.position - q;
    const double dist = glm::length(d);
    return !(dist > 4.0 * tracer.epsilon()) ||
           !tracer.occluded(scene::Ray{glm::vec3(q), glm::vec3(d / dist), 0.0f, float(dist - 4.0 * tracer.epsilon())});
}

} // namespace

std::vector<lattice::RuntimeLight> runtimeLights(const scene::Scene& sc) {
    std::vector<lattice::RuntimeLight> out;
    for (std::size_t i = 0; i < sc.lights.size(); ++i) {
        const scene::Light& l = sc.lights[i];
        if (!l.runtime) continue;
        lattice::RuntimeLight r;
        r.name = l.name.empty() ? "light " + std::to_string(i) : l.name.substr(0, std::size_t(kMaxLightNameBytes));
        r.position = glm::vec3(l.position);
        if (l.isDelta()) r.direction = glm::vec3(glm::normalize(l.direction));
        switch (l.type) {
        case scene::LightType::Point:
            r.type = lattice::RuntimeLightType::Point;
            r.intensity = glm::vec3(l.intensity);
            break;
        case scene::LightType::Spot:
            r.type = lattice::RuntimeLightType::Spot;
            r.intensity = glm::vec3(l.intensity);
            r.cosInner = float(std::cos(l.innerAngle));
            r.cosOuter = float(std::cos(l.outerAngle));
            break;
        case scene::LightType::Directional:
            r.type = lattice::RuntimeLightType::Directional;
            r.intensity = glm::vec3(l.irradiance);
            r.angularRadius = float(l.angularRadius);
            break;
        case scene::LightType::Sphere:
            r.type = lattice::RuntimeLightType::Sphere;
            r.position = glm::vec3(l.center);
            r.radius = float(l.radius);
            r.intensity = glm::vec3(l.radiance);
            break;
        case scene::LightType::Rect:
            r.type = lattice::RuntimeLightType::Rect;
            r.position = glm::vec3(l.corner);
            r.edgeU = glm::vec3(l.edgeU);
            r.edgeV = glm::vec3(l.edgeV);
            r.twoSided = l.twoSided;
            r.intensity = glm::vec3(l.radiance);
            break;
        }
        out.push_back(std::move(r));
    }
    if (out.size() > std::size_t(kMaxRuntimeLights))
        throw InvalidArgument("the scene has " + std::to_string(out.size()) + " lights with \"bake\": \"runtime\"; a probe file holds at most " +
                              std::to_string(kMaxRuntimeLights));
    return out;
}

void runtimeLightVisibility(const scene::RayTracer& tracer, const glm::dvec3& p, float* out) {
    const float inf = std::numeric_limits<float>::infinity();
    std::size_t j = 0;
    for (const scene::Light& l : tracer.scene().lights) {
        if (!l.runtime) continue;
        double v = 0.0;
        if (l.type == scene::LightType::Sphere || l.type == scene::LightType::Rect) {
            SplitMix64 pattern(0x5eed0f1a7e5ull); // one fixed jitter for every probe: no noise between them
            v = cubemap::areaLightVisibility(tracer, l, p, kAreaVisibilitySamples, pattern);
        } else if (l.type == scene::LightType::Directional) {
            const glm::dvec3 toSun = -glm::normalize(l.direction);
            if (l.angularRadius <= 0.0) {
                v = centreVisible(tracer, l, p) ? 1.0 : 0.0;
            } else {
                // A Vogel spiral over the disc: equal areas of the disc's tangent plane.
                const Frame frame = Frame::fromZ(toSun);
                const double tanR = std::tan(l.angularRadius), golden = kPi * (3.0 - std::sqrt(5.0));
                int lit = 0;
                for (int s = 0; s < kSunDiscRays; ++s) {
                    const double r = tanR * std::sqrt((s + 0.5) / kSunDiscRays), phi = golden * s;
                    const glm::dvec3 d = glm::normalize(frame.toWorld(glm::dvec3(r * std::cos(phi), r * std::sin(phi), 1.0)));
                    lit += tracer.occluded(scene::Ray{glm::vec3(p), glm::vec3(d), 0.0f, inf}) ? 0 : 1;
                }
                v = double(lit) / kSunDiscRays;
            }
        } else {
            v = centreVisible(tracer, l, p) ? 1.0 : 0.0;
        }
        out[j++] = float(v);
    }
}

std::uint64_t runtimeLightEdgeDistance(const scene::RayTracer& tracer, const glm::dvec3& p, double spacing, float* out) {
    std::uint64_t rays = 0;
    std::size_t j = 0;
    for (const scene::Light& l : tracer.scene().lights) {
        if (!l.runtime) continue;
        float& d = out[j++];
        d = 0.0f;
        if (!l.isDelta()) continue; // sphere and rect lights blend their fraction
        // The shadow ray of the light's centre (a sun's disc is 0.5° across: its edge is hard
        // at a probe's scale).
        auto lit = [&](const glm::dvec3& q) {
            ++rays;
            return centreVisible(tracer, l, q);
        };
        const glm::dvec3 towards = l.type == scene::LightType::Directional ? -glm::normalize(l.direction) : l.position - p;
        if (!(glm::length(towards) > 4.0 * tracer.epsilon())) { // at the light itself: lit, no edge near
            d = 1.0f;
            continue;
        }
        const Frame frame = Frame::fromZ(glm::normalize(towards));
        const bool here = lit(p);
        double nearest = 1.0;
        for (int k = 0; k < kEdgeDirections; ++k) {
            const double phi = 2.0 * kPi * (k + 0.5) / kEdgeDirections;
            const glm::dvec3 dir = frame.toWorld(glm::dvec3(std::cos(phi), std::sin(phi), 0.0));
            // The first step where the shadow ray changes, among those that start nearer than
            // the nearest change found so far (the step that straddles it may hold a nearer one).
            double lo = 0.0, hi = -1.0;
            for (int s = 1; s <= kEdgeSteps && double(s - 1) / kEdgeSteps < nearest; ++s)
                if (lit(p + spacing * (double(s) / kEdgeSteps) * dir) != here) {
                    lo = double(s - 1) / kEdgeSteps;
                    hi = double(s) / kEdgeSteps;
                    break;
                }
            if (hi < 0.0) continue;
            for (int b = 0; b < kEdgeBisections; ++b) {
                const double m = 0.5 * (lo + hi);
                (lit(p + spacing * m * dir) != here ? hi : lo) = m;
            }
            nearest = std::min(nearest, 0.5 * (lo + hi));
        }
        d = float((here ? nearest : -nearest) * spacing);
    }
    return rays;
}

} // namespace nimbus::bake
