#include <nimbus/scene/scene.h>

#include <nimbus/core/error.h>
#include <nimbus/sh/image_view.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace nimbus::scene {

glm::dvec3 Material::albedoAt(const glm::dvec2& uv) const {
    if (!albedoTexture) return albedo;
    const image::Image& tex = *albedoTexture;
    const double fu = uv.x - std::floor(uv.x), fv = 1.0 - (uv.y - std::floor(uv.y)); // v up
    const int x = std::min(tex.width - 1, std::max(0, int(fu * tex.width)));
    const int y = std::min(tex.height - 1, std::max(0, int(fv * tex.height)));
    const float* px = tex.pixel(x, y);
    return albedo * glm::dvec3(px[0], px[1], px[2]);
}

double Light::spotFalloff(const glm::dvec3& dirFromLight) const {
    const double c = glm::dot(glm::normalize(dirFromLight), direction);
    const double cosOuter = std::cos(outerAngle), cosInner = std::cos(innerAngle);
    if (c <= cosOuter) return 0.0;
    if (c >= cosInner) return 1.0;
    const double x = (c - cosOuter) / (cosInner - cosOuter);
    return x * x * (3.0 - 2.0 * x);
}

glm::dvec3 Environment::eval(const glm::dvec3& dirIn) const {
    switch (type) {
    case EnvironmentType::None: return glm::dvec3(0.0);
    case EnvironmentType::Constant: return radiance;
    case EnvironmentType::Image: {
        // Rotating the map by +rotation about +Y means looking it up at the inverse rotation;
        // flipping it left to right (u → 1 − u, longitude → −longitude) negates x in map space.
        const double c = std::cos(rotation), s = std::sin(rotation);
        const glm::dvec3 d((flip ? -1.0 : 1.0) * (c * dirIn.x - s * dirIn.z), dirIn.y, s * dirIn.x + c * dirIn.z);
        const sh::RgbImageView view{image->width, image->height, image->rgb};
        return scale * sh::latLongLookup(view, d);
    }
    case EnvironmentType::Sky: {
        const glm::dvec3 d = glm::normalize(dirIn);
        if (d.y <= 0.0) return ground;
        // CIE standard clear sky, type 12 (ISO 15469:2004): gradation a, b; indicatrix c, d, e.
        constexpr double a = -1.0, b = -0.32, cc = 10.0, dd = -3.0, e = 0.45;
        auto gradation = [&](double cosTheta) { return 1.0 + a * std::exp(b / std::max(cosTheta, 1e-6)); };
        auto indicatrix = [&](double gamma) {
            return 1.0 + cc * (std::exp(dd * gamma) - std::exp(dd * std::numbers::pi / 2)) + e * std::cos(gamma) * std::cos(gamma);
        };
        const double gamma = std::acos(std::clamp(glm::dot(d, sunDirection), -1.0, 1.0));
        const double sunZenith = std::acos(std::clamp(sunDirection.y, -1.0, 1.0));
        const double rel = indicatrix(gamma) * gradation(d.y) / (indicatrix(sunZenith) * gradation(1.0));
        return zenith * rel;
    }
    }
    return glm::dvec3(0.0);
}

bool Environment::isBlack() const {
    switch (type) {
    case EnvironmentType::None: return true;
    case EnvironmentType::Constant: return radiance == glm::dvec3(0.0);
    case EnvironmentType::Image:
        if (scale == 0.0) return true;
        return std::all_of(image->rgb.begin(), image->rgb.end(), [](float v) { return v == 0.0f; });
    case EnvironmentType::Sky: return zenith == glm::dvec3(0.0) && ground == glm::dvec3(0.0);
    }
    return true;
}

void Bounds::extend(const glm::dvec3& p) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
}

Bounds Scene::bounds() const {
    Bounds b;
    for (const Mesh& m : meshes)
        for (const glm::vec3& p : m.positions) b.extend(glm::dvec3(p));
    for (const Light& l : lights) {
        if (l.type == LightType::Sphere) {
            b.extend(l.center - glm::dvec3(l.radius));
            b.extend(l.center + glm::dvec3(l.radius));
        } else if (l.type == LightType::Rect) {
            b.extend(l.corner);
            b.extend(l.corner + l.edgeU);
            b.extend(l.corner + l.edgeV);
            b.extend(l.corner + l.edgeU + l.edgeV);
        }
    }
    return b;
}

std::size_t Scene::triangleCount() const {
    std::size_t n = 0;
    for (const Mesh& m : meshes) n += m.triangles.size();
    return n;
}

void Scene::requireSomethingLit() const {
    for (const Light& l : lights) {
        const glm::dvec3 power = l.intensity + l.irradiance + l.radiance;
        if (power.x > 0.0 || power.y > 0.0 || power.z > 0.0) return;
    }
    for (const Mesh& m : meshes)
        for (std::uint32_t id : m.materials)
            if (materials[id].emissive()) return;
    if (!environment.isBlack()) return;
    throw FileError(path.string() + ": nothing lights the scene: expected a light with non-zero power, an "
                                    "emissive material on a mesh, or a non-black environment");
}

} // namespace nimbus::scene
