// Light sampling shared by the capture's radiosity passes and the reference path tracer.
#include <nimbus/cubemap/capture.h>

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/sampling.h>
#include <nimbus/sh/basis.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>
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

// Uniform solid-angle sampling of a rectangle seen from a point (Ureña, Fajardo and King 2013,
// "An area-preserving parametrization for spherical rectangles"; the formulation of Blender
// Cycles). `x`, `y`: the rectangle's orthonormal edge directions, lengths `lx`, `ly`.
class SphericalRectangle {
public:
    SphericalRectangle(const glm::dvec3& o, const glm::dvec3& corner, const glm::dvec3& x, const glm::dvec3& y, double lx, double ly)
        : mO(o), mX(x), mY(y), mZ(glm::cross(x, y)) {
        const glm::dvec3 d = corner - o;
        mZ0 = glm::dot(d, mZ);
        if (mZ0 > 0.0) { // z points away from the rectangle
            mZ = -mZ;
            mZ0 = -mZ0;
        }
        mX0 = glm::dot(d, mX);
        mY0 = glm::dot(d, mY);
        mX1 = mX0 + lx;
        mY1 = mY0 + ly;
        // The normals of the four great-circle edges (their z components) and the internal angles.
        const double diff[4] = {mX0 - mX1, mY1 - mY0, mX1 - mX0, mY0 - mY1};
        const double a[4] = {mY0, mX1, mY1, mX0};
        double nz[4];
        for (int i = 0; i < 4; ++i) {
            const double v = a[i] * diff[i];
            nz[i] = v / std::sqrt(mZ0 * mZ0 * diff[i] * diff[i] + v * v);
        }
        auto angle = [](double c) { return std::acos(std::clamp(c, -1.0, 1.0)); };
        const double g0 = angle(-nz[0] * nz[1]), g1 = angle(-nz[1] * nz[2]), g2 = angle(-nz[2] * nz[3]), g3 = angle(-nz[3] * nz[0]);
        mB0 = nz[0];
        mB1 = nz[2];
        mK = 2.0 * kPi - g2 - g3;
        mSolidAngle = std::max(0.0, g0 + g1 - mK);
    }
    double solidAngle() const { return mSolidAngle; }
    /// The point on the rectangle for (u, v) in [0, 1)²: uniform in solid angle.
    glm::dvec3 sample(double u, double v) const {
        const double au = u * mSolidAngle + mK;
        const double fu = (std::cos(au) * mB0 - mB1) / std::sin(au);
        const double cu = std::clamp((fu > 0.0 ? 1.0 : -1.0) / std::sqrt(fu * fu + mB0 * mB0), -1.0, 1.0);
        const double xu = std::clamp(-(cu * mZ0) / std::max(std::sqrt(1.0 - cu * cu), 1e-12), mX0, mX1);
        const double d = std::sqrt(xu * xu + mZ0 * mZ0);
        const double h0 = mY0 / std::sqrt(d * d + mY0 * mY0), h1 = mY1 / std::sqrt(d * d + mY1 * mY1);
        const double hv = h0 + v * (h1 - h0), hv2 = hv * hv;
        const double yv = hv2 < 1.0 - 1e-12 ? hv * d / std::sqrt(1.0 - hv2) : mY1;
        return mO + xu * mX + yv * mY + mZ0 * mZ;
    }

private:
    glm::dvec3 mO, mX, mY, mZ;
    double mZ0 = 0, mX0 = 0, mY0 = 0, mX1 = 0, mY1 = 0, mB0 = 0, mB1 = 0, mK = 0, mSolidAngle = 0;
};

// The m² stratified samples of a sphere or rect light seen from p, jittered from rng: calls
// sample(w, tfar, weight) with the direction, the shadow ray's length (short of the light) and
// the solid angle the sample stands for. Returns false (no samples) where p sees none of it.
template <class Sample>
bool forEachAreaSample(const scene::RayTracer& tracer, const Light& l, const glm::dvec3& p, int m, SplitMix64& rng, Sample&& sample) {
    const double count = double(m) * double(m);
    if (l.type == LightType::Sphere) {
        const glm::dvec3 d = l.center - p;
        const double dist2 = glm::dot(d, d);
        if (dist2 <= l.radius * l.radius) return false;
        const double dist = std::sqrt(dist2);
        const glm::dvec3 axis = d / dist;
        const double cosMax = std::sqrt(std::max(0.0, 1.0 - l.radius * l.radius / dist2));
        const double omega = 2.0 * kPi * (1.0 - cosMax);
        const Frame f = Frame::fromZ(axis);
        for (int a = 0; a < m; ++a)
            for (int b = 0; b < m; ++b) {
                const double cosT = 1.0 - (a + rng.uniform()) / m * (1.0 - cosMax);
                const double sinT = std::sqrt(std::max(0.0, 1.0 - cosT * cosT));
                const double phi = 2.0 * kPi * (b + rng.uniform()) / m;
                const glm::dvec3 w = glm::normalize(sinT * std::cos(phi) * f.x + sinT * std::sin(phi) * f.y + cosT * axis);
                const double bw = glm::dot(d, w);
                const double t = bw - std::sqrt(std::max(0.0, bw * bw - (dist2 - l.radius * l.radius)));
                sample(w, t - kShadowMargin * tracer.epsilon(), omega / count);
            }
        return true;
    }
    if (l.type != LightType::Rect) return false;
    const glm::dvec3 cr = glm::cross(l.edgeU, l.edgeV);
    const double area = glm::length(cr);
    const glm::dvec3 nl = cr / area;
    const double side = glm::dot(p - l.corner, nl);
    if (side == 0.0 || (side < 0.0 && !l.twoSided)) return false;
    const double lu = glm::length(l.edgeU), lv = glm::length(l.edgeV);
    const bool rectangle = std::abs(glm::dot(l.edgeU, l.edgeV)) <= 1e-9 * lu * lv;
    const SphericalRectangle sr(p, l.corner, l.edgeU / lu, l.edgeV / lv, lu, lv);
    if (rectangle && !(sr.solidAngle() > 0.0)) return false;
    for (int a = 0; a < m; ++a)
        for (int b = 0; b < m; ++b) {
            const double u = (a + rng.uniform()) / m, v = (b + rng.uniform()) / m;
            const glm::dvec3 q = rectangle ? sr.sample(u, v) : l.corner + u * l.edgeU + v * l.edgeV;
            const glm::dvec3 d = q - p;
            const double t = glm::length(d);
            if (!(t > 0.0)) continue;
            const glm::dvec3 w = d / t;
            const double cosL = std::abs(glm::dot(nl, w));
            // Uniform in solid angle: Ω/N each; uniform in area: A cos θ_l / (r² N). The
            // shadow ray stops short of the light's plane by the margin along the ray.
            const double weight = rectangle ? sr.solidAngle() / count : area * cosL / (t * t * count);
            sample(w, t - kShadowMargin * tracer.epsilon() / std::max(cosL, 1e-3), weight);
        }
    return true;
}

void checkSamples(const char* what, int samplesPerAxis) {
    if (samplesPerAxis < 1 || samplesPerAxis > 4096)
        throw InvalidArgument(std::string(what) + ": samplesPerAxis " + std::to_string(samplesPerAxis) + ": expected 1 to 4096");
}

} // namespace

sh::RadianceSH areaLightsSH(const scene::RayTracer& tracer, const glm::dvec3& p, int order, int samplesPerAxis, SplitMix64& rng, LightSet lights) {
    sh::RadianceSH out(order);
    checkSamples("cubemap::areaLightsSH", samplesPerAxis);
    std::vector<double> y(out.size());
    for (const Light& l : tracer.scene().lights) {
        if ((lights == LightSet::Baked && l.runtime) || (lights == LightSet::Runtime && !l.runtime)) continue;
        // One sample: the light's radiance from direction w, weighted by the solid angle it
        // stands for, if nothing is in between up to `tfar` (short of the light itself).
        forEachAreaSample(tracer, l, p, samplesPerAxis, rng, [&](const glm::dvec3& w, double tfar, double weight) {
            if (!(weight > 0.0) || !std::isfinite(weight)) return;
            if (!visible(tracer, p, w, tfar)) return;
            sh::evalBasis(order, w, y);
            for (std::size_t i = 0; i < out.size(); ++i) out[i] += l.radiance * (weight * y[i]);
        });
    }
    return out;
}

double areaLightVisibility(const scene::RayTracer& tracer, const scene::Light& light, const glm::dvec3& p, int samplesPerAxis, SplitMix64& rng) {
    checkSamples("cubemap::areaLightVisibility", samplesPerAxis);
    double seen = 0.0, total = 0.0;
    const bool any = forEachAreaSample(tracer, light, p, samplesPerAxis, rng, [&](const glm::dvec3& w, double tfar, double weight) {
        if (!(weight > 0.0) || !std::isfinite(weight)) return;
        total += weight;
        if (visible(tracer, p, w, tfar)) seen += weight;
    });
    return any && total > 0.0 ? seen / total : 1.0;
}

namespace {

// Every light's light at x by next-event estimation, each direction w towards it weighted by
// weight(w) (skipped where that is not positive), shadow rays leaving from origin(w).
// With ShadowRays::ThroughMedia, each unoccluded shadow ray also carries the transmittance of
// the scene's media up to the light.
template <class Weight, class Origin>
glm::dvec3 weightedLights(const scene::RayTracer& tracer, const glm::dvec3& x, SplitMix64& rng, int areaSamples, bool includeAreaLights,
                          ShadowRays shadows, Weight&& weight, Origin&& origin) {
    const std::vector<scene::Medium>& media = tracer.scene().media;
    const bool throughMedia = shadows == ShadowRays::ThroughMedia && !media.empty();
    const auto seen = [&](const glm::dvec3& o, const glm::dvec3& w, double tfar) -> double {
        if (!visible(tracer, o, w, tfar)) return 0.0;
        return throughMedia ? std::exp(-scene::MediumRay(media, o, w, tfar).opticalDepth()) : 1.0;
    };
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
                    const double c = weight(w);
                    if (c <= 0.0) break;
                    double power = 1.0 / (dist * dist);
                    if (l.type == LightType::Spot) power *= l.spotFalloff(-w);
                    if (power == 0.0) break;
                    const glm::dvec3 o = origin(w);
                    contribution += l.intensity * (power * c * seen(o, w, glm::length(l.position - o) - kShadowMargin * tracer.epsilon()));
                    break;
                }
                case LightType::Directional: {
                    const glm::dvec3 toL = -l.direction;
                    if (l.angularRadius <= 0.0) {
                        const double c = weight(toL);
                        if (c > 0.0) contribution += l.irradiance * (c * seen(origin(toL), toL, std::numeric_limits<double>::infinity()));
                    } else {
                        const double cosMax = std::cos(l.angularRadius);
                        const glm::dvec3 w = uniformConeDirection(toL, cosMax, rng);
                        const double c = weight(w);
                        const double pdf = 1.0 / (2.0 * kPi * (1.0 - cosMax));
                        const double L = 1.0 / (kPi * std::sin(l.angularRadius) * std::sin(l.angularRadius));
                        if (c > 0.0) contribution += l.irradiance * (L * c / pdf * seen(origin(w), w, std::numeric_limits<double>::infinity()));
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
                    const double c = weight(w);
                    if (c <= 0.0) break;
                    const glm::dvec3 o = origin(w);
                    const glm::dvec3 oc = l.center - o;
                    const double b = glm::dot(oc, w);
                    const double disc = b * b - (glm::dot(oc, oc) - l.radius * l.radius);
                    const double t = disc > 0.0 ? b - std::sqrt(disc) : b;
                    const double pdf = 1.0 / (2.0 * kPi * (1.0 - cosMax));
                    contribution += l.radiance * (c / pdf * seen(o, w, t - kShadowMargin * tracer.epsilon()));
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
                    const double c = weight(w);
                    if (cosL <= 0.0 || c <= 0.0) break;
                    const glm::dvec3 o = origin(w);
                    // The ray leaves from the offset origin along the direction taken from x, so it
                    // meets the light's plane up to ε/cos θ earlier than |y − o|: stop well before.
                    contribution += l.radiance * (c * cosL * area / dist2 *
                                                  seen(o, w, glm::length(y - o) - kShadowMargin * tracer.epsilon() / std::max(cosL, 1e-3)));
                    break;
                }
                }
            e += contribution / double(samples);
        }
    }
    return e;
}

} // namespace

glm::dvec3 lightIrradiance(const scene::RayTracer& tracer, const glm::dvec3& x, const glm::dvec3& n, const glm::dvec3& ng,
                           SplitMix64& rng, int areaSamples, bool includeAreaLights, ShadowRays shadows) {
    return weightedLights(
        tracer, x, rng, areaSamples, includeAreaLights, shadows, [&](const glm::dvec3& w) { return glm::dot(n, w); },
        [&](const glm::dvec3& w) { return tracer.offsetFrom(x, ng, w); });
}

glm::dvec3 lightInScattering(const scene::RayTracer& tracer, const glm::dvec3& x, const glm::dvec3& view, double g, SplitMix64& rng,
                             int areaSamples, ShadowRays shadows) {
    const glm::dvec3 v = glm::normalize(view);
    return weightedLights(
        tracer, x, rng, areaSamples, true, shadows, [&](const glm::dvec3& w) { return henyeyGreenstein(glm::dot(w, v), g); },
        [&](const glm::dvec3&) { return x; });
}

} // namespace nimbus::cubemap
