#include <nimbus/sh/image_view.h>

#include <nimbus/core/error.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace nimbus::sh {

void requireValidImage(const RgbImageView& image, const char* who) {
    if (image.width <= 0 || image.height <= 0)
        NIMBUS_THROW(InvalidArgument(std::string(who) + ": image: expected a non-empty image, got " +
                                     std::to_string(image.width) + "x" + std::to_string(image.height)));
    const std::size_t expected = std::size_t(image.width) * std::size_t(image.height) * 3;
    if (image.rgb.size() != expected)
        NIMBUS_THROW(InvalidArgument(std::string(who) + ": image: expected " +
                                     std::to_string(expected) + " floats, got " +
                                     std::to_string(image.rgb.size())));
    for (std::size_t k = 0; k < expected; ++k)
        if (!std::isfinite(image.rgb[k]))
            NIMBUS_THROW(InvalidArgument(std::string(who) + ": image: pixel (" +
                                         std::to_string((k / 3) % std::size_t(image.width)) + ", " +
                                         std::to_string((k / 3) / std::size_t(image.width)) +
                                         "): expected finite values, got " +
                                         std::to_string(image.rgb[k])));
}

glm::dvec3 latLongDirection(double theta, double phi) {
    const double st = std::sin(theta);
    return {st * std::sin(phi), std::cos(theta), -st * std::cos(phi)};
}

glm::dvec3 latLongPixelDirection(int col, int row, int width, int height) {
    const double theta = std::numbers::pi * (row + 0.5) / height;
    const double phi = 2.0 * std::numbers::pi * (col + 0.5) / width;
    return latLongDirection(theta, phi);
}

void latLongImageCoords(const glm::dvec3& dirIn, int width, int height, double& u, double& v) {
    const glm::dvec3 d = glm::normalize(dirIn);
    const double theta = std::acos(std::clamp(d.y, -1.0, 1.0));
    double phi = std::atan2(d.x, -d.z);
    if (phi < 0.0) phi += 2.0 * std::numbers::pi;
    u = phi / (2.0 * std::numbers::pi) * width;
    v = theta / std::numbers::pi * height;
}

glm::dvec3 latLongLookup(const RgbImageView& image, const glm::dvec3& dir) {
    double u, v;
    latLongImageCoords(dir, image.width, image.height, u, v);
    const double fx = u - 0.5, fy = v - 0.5;
    const double x0f = std::floor(fx), y0f = std::floor(fy);
    const double ax = fx - x0f, ay = fy - y0f;
    const int w = image.width, h = image.height;
    auto wrapX = [w](int x) { return ((x % w) + w) % w; };
    auto clampY = [h](int y) { return std::clamp(y, 0, h - 1); };
    const int x0 = wrapX(int(x0f)), x1 = wrapX(int(x0f) + 1);
    const int y0 = clampY(int(y0f)), y1 = clampY(int(y0f) + 1);
    return (1 - ay) * ((1 - ax) * image.pixel(x0, y0) + ax * image.pixel(x1, y0)) +
           ay * ((1 - ax) * image.pixel(x0, y1) + ax * image.pixel(x1, y1));
}

bool angularMapPixelDirection(int col, int row, int width, int height, glm::dvec3& dir) {
    const double u = 2.0 * (col + 0.5) / width - 1.0;
    const double v = 1.0 - 2.0 * (row + 0.5) / height;
    const double r = std::sqrt(u * u + v * v);
    if (r > 1.0) return false;
    if (r == 0.0) {
        dir = {0.0, 0.0, 1.0};
        return true;
    }
    const double s = std::sin(std::numbers::pi * r) / r;
    dir = {u * s, v * s, std::cos(std::numbers::pi * r)};
    return true;
}

} // namespace nimbus::sh
