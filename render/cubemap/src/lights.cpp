// Light sampling shared by the capture's radiosity passes and the reference path tracer.
#include <nimbus/cubemap/capture.h>

#include <nimbus/core/constants.h>
#include <nimbus/core/sampling.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <limits>

namespace nimbus::cubemap {

namespace {

using scene::Light;
using scene::LightType;
// Shadow rays towards a light stop this many scene epsilons short of it (RayTracer::epsilon).
constexpr double kShadowMargin = 4.0;

bool visible(const scene::RayTracer& tracer, const glm::dvec3& from, const glm::dvec3& dir, double dist) {
    return !tracer.occluded(scene::Ray{glm::vec3(from), glm::vec3(dir), 0.0f, float(dist)});
}

} // namespace

glm::dvec3 lightIrradiance(const scene::RayTracer& tracer, const glm::dvec3& x, const glm::dvec3& n, const glm::dvec3& ng,
                           SplitMix64& rng, int areaSamples, bool includeAreaLights) {
    glm::dvec3 e(0.0);
    for (const Light& l : tracer.scene().lights) {
        const int samples = l.isDelta() || (l.type == LightType::Directional && l.angularRadius <= 0.0) ? 1 : std::max(1, areaSamples);
        if (!includeAreaLights && (l.type == LightType::Sphere || l.type == LightType::Rect)) continue;
        for (int s = 0; s < samples; ++s) {
            glm::dvec3 contribution(0.0);
            switch (l.type) {
                case LightType::Point:
                case LightType::Spot: {
                    const glm::dvec3 d = l.position - x;
                    const double dist = glm::length(d);
                    const glm::dvec3 w = d / dist;
                    const double c = glm::dot(n, w);
                    if (c <= 0.0) break;
                    double power = 1.0 / (dist * dist);
                    if (l.type == LightType::Spot) power *= l.spotFalloff(-w);
                    if (power == 0.0) break;
                    const glm::dvec3 o = tracer.offsetFrom(x, ng, w);
                    if (visible(tracer, o, w, glm::length(l.position - o) - kShadowMargin * tracer.epsilon())) contribution += l.intensity * (power * c);
                    break;
                }
                case LightType::Directional: {
                    const glm::dvec3 toL = -l.direction;
                    if (l.angularRadius <= 0.0) {
                        const double c = glm::dot(n, toL);
                        if (c > 0.0 && visible(tracer, tracer.offsetFrom(x, ng, toL), toL, std::numeric_limits<double>::infinity()))
                            contribution += l.irradiance * c;
                    } else {
                        const double cosMax = std::cos(l.angularRadius);
                        const glm::dvec3 w = uniformConeDirection(toL, cosMax, rng);
                        const double c = glm::dot(n, w);
                        const double pdf = 1.0 / (2.0 * kPi * (1.0 - cosMax));
                        const double L = 1.0 / (kPi * std::sin(l.angularRadius) * std::sin(l.angularRadius));
                        if (c > 0.0 && visible(tracer, tracer.offsetFrom(x, ng, w), w, std::numeric_limits<double>::infinity()))
                            contribution += l.irradiance * (L * c / pdf);
                    }
                    break;
                }
                case LightType::Sphere: {
                    const glm::dvec3 d = l.center - x;
                    const double dist2 = glm::dot(d, d);
                    if (dist2 <= l.radius * l.radius) break;
                    const double dist = std::sqrt(dist2);
                    const double cosMax = std::sqrt(std::max(0.0, 1.0 - l.radius * l.radius / dist2));
                    const glm::dvec3 w = uniformConeDirection(d / dist, cosMax, rng);
                    const double c = glm::dot(n, w);
                    if (c <= 0.0) break;
                    const glm::dvec3 o = tracer.offsetFrom(x, ng, w);
                    const glm::dvec3 oc = l.center - o;
                    const double b = glm::dot(oc, w);
                    const double disc = b * b - (glm::dot(oc, oc) - l.radius * l.radius);
                    const double t = disc > 0.0 ? b - std::sqrt(disc) : b;
                    const double pdf = 1.0 / (2.0 * kPi * (1.0 - cosMax));
                    if (visible(tracer, o, w, t - kShadowMargin * tracer.epsilon())) contribution += l.radiance * (c / pdf);
                    break;
                }
                case LightType::Rect: {
                    const glm::dvec3 y = l.corner + rng.uniform() * l.edgeU + rng.uniform() * l.edgeV;
                    const glm::dvec3 cr = glm::cross(l.edgeU, l.edgeV);
                    const double area = glm::length(cr);
                    const glm::dvec3 nl = cr / area;
                    const glm::dvec3 d = y - x;
                    const double dist2 = glm::dot(d, d);
                    const double dist = std::sqrt(dist2);
                    const glm::dvec3 w = d / dist;
                    double cosL = -glm::dot(nl, w);
                    if (l.twoSided) cosL = std::abs(cosL);
                    const double c = glm::dot(n, w);
                    if (cosL <= 0.0 || c <= 0.0) break;
                    const glm::dvec3 o = tracer.offsetFrom(x, ng, w);
                    // The ray leaves from the offset origin along the direction taken from x, so it
                    // meets the light's plane up to ε/cos θ earlier than |y − o|: stop well before.
                    if (visible(tracer, o, w, glm::length(y - o) - kShadowMargin * tracer.epsilon() / std::max(cosL, 1e-3)))
                        contribution += l.radiance * (c * cosL * area / dist2);
                    break;
                }
                }
            e += contribution / double(samples);
        }
    }
    return e;
}

} // namespace nimbus::cubemap
