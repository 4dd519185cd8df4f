// nimbus/sh/image_view.h — a non-owning view of an RGB float image, and the lat-long map.
//
// Pixels are interleaved RGB floats, row-major, row 0 at the top: the value of pixel
// (col, row) channel c is rgb[(row * width + col) * 3 + c]. Values are radiance in
// W·sr⁻¹·m⁻² (or any linear quantity). nimbus/image/image.h produces such views from files.
//
// Lat-long (equirectangular) convention, world right-handed with +Y up:
//     θ = π (row + ½) / H       polar angle measured from +Y (row 0 looks up)
//     φ = 2π (col + ½) / W      azimuth
//     dir = (sin θ cos φ, cos θ, −sin θ sin φ)
// so the centre column of the image (φ = π) looks along −X, φ = π/2 along −Z.
#pragma once

#include <glm/vec3.hpp>

#include <cstddef>
#include <span>

namespace nimbus::sh {

struct RgbImageView {
    int width = 0;
    int height = 0;
    std::span<const float> rgb; ///< width * height * 3 floats

    glm::dvec3 pixel(int col, int row) const {
        const std::size_t k = (std::size_t(row) * std::size_t(width) + std::size_t(col)) * 3;
        return {rgb[k], rgb[k + 1], rgb[k + 2]};
    }
};

/// Throws InvalidArgument unless the view is non-empty, sized width*height*3 and finite.
void requireValidImage(const RgbImageView& image, const char* who);

/// Direction of lat-long angles (θ from +Y, φ azimuth) as documented above.
glm::dvec3 latLongDirection(double theta, double phi);
/// Direction at the centre of lat-long pixel (col, row) of a W×H image.
glm::dvec3 latLongPixelDirection(int col, int row, int width, int height);
/// Continuous lat-long image coordinates (u, v) in pixels (pixel centres at +½) of `dir`.
void latLongImageCoords(const glm::dvec3& dir, int width, int height, double& u, double& v);
/// Bilinear lookup in a lat-long image, wrapping in φ and clamping in θ.
glm::dvec3 latLongLookup(const RgbImageView& image, const glm::dvec3& dir);

/// Debevec's angular map ("light probe") format: for image coordinates u, v in [−1, 1]
/// (u to the right, v up, the disc of radius 1 inscribed in a square image), r = √(u²+v²),
/// the direction is (u/r · sin πr, v/r · sin πr, cos πr): the centre looks along +Z, the rim
/// along −Z. Pixels with r > 1 carry no direction.
/// Returns false where the pixel centre lies outside the disc.
bool angularMapPixelDirection(int col, int row, int width, int height, glm::dvec3& dir);

} // namespace nimbus::sh
