// nimbus/sh/cubemap.h — the cube-map convention, texel solid angles, cross layouts and the
// precomputed-table projection of a 6×R×R cube map onto SH.
//
// Convention. World right-handed, +Y up. Each face is stored as seen by a viewer at the
// centre of the cube looking along the face's axis, with the up and right vectors below.
// A texel (i, j) of an R×R face has its centre at s = (i + ½)/R (rightwards) and
// t = (j + ½)/R (downwards, row 0 at the top), and looks along
//     dir = forward + (2s − 1)·right + (1 − 2t)·up          (normalised afterwards)
//
//     face   forward  up    right
//     PosX    +X      +Y     +Z
//     NegX    −X      +Y     −Z
//     PosY    +Y      +Z     +X
//     NegY    −Y      −Z     +X
//     PosZ    +Z      +Y     −X
//     NegZ    −Z      +Y     +X
//
// Unfolded, the faces join without seams in the horizontal cross below (each cell drawn
// with its up at the top); the vertical cross stores PosZ rotated by 180°:
//
//     horizontal cross (4×3)             vertical cross (3×4)
//           ┌────┐                             ┌────┐
//           │ +Y │                             │ +Y │
//     ┌────┬┴───┬┴───┬────┐             ┌────┼────┼────┐
//     │ −X │ −Z │ +X │ +Z │             │ −X │ −Z │ +X │
//     └────┴┬───┬┴───┴────┘             └────┼────┼────┘
//           │ −Y │                             │ −Y │
//           └────┘                             ├────┤
//                                              │+Z ↻│  (upside down)
//                                              └────┘
//
// Cube-map data layout (CubeMapView): face-major in CubeFace order, then rows j, then
// columns i, interleaved RGB floats: rgb[((face·R + j)·R + i)·3 + c].
//
// Thread-safety: free functions are pure; a CubeProjection is immutable after
// construction and project() may be called from many threads at once.
#pragma once

#include <nimbus/sh/coeffs.h>
#include <nimbus/sh/image_view.h>

#include <glm/vec3.hpp>

#include <array>
#include <cstddef>
#include <functional>
#include <span>
#include <vector>

namespace nimbus::sh {

enum class CubeFace : int { PosX = 0, NegX = 1, PosY = 2, NegY = 3, PosZ = 4, NegZ = 5 };
inline constexpr int kCubeFaceCount = 6;

struct CubeFaceFrame {
    glm::dvec3 forward, up, right;
};
/// The forward/up/right vectors of the table above.
const CubeFaceFrame& cubeFaceFrame(CubeFace face);

/// A location on the cube: a face and continuous coordinates s, t in [0, 1].
struct CubeCoord {
    CubeFace face;
    double s, t;
};

/// Unit direction through (face, s, t).
glm::dvec3 cubeDirection(CubeFace face, double s, double t);
/// Unit direction through the centre of texel (i, j) of an R×R face.
glm::dvec3 cubeTexelDirection(CubeFace face, int i, int j, int resolution);
/// The face and (s, t) a direction passes through; the inverse of cubeDirection.
/// Ties between faces (|x| = |y| etc.) go to the first face in CubeFace order.
CubeCoord cubeCoord(const glm::dvec3& dir);

/// Exact solid angle of texel (i, j) of an R×R face (the integral of the projected area,
/// Note [Texel solid angle] in cubemap.cpp). Identical for all six faces.
double cubeTexelSolidAngle(int i, int j, int resolution);

/// A non-owning view of 6×R×R RGB texels in the layout described above.
struct CubeMapView {
    int resolution = 0;
    std::span<const float> rgb; ///< 6 * R * R * 3 floats
};

/// Owning cube-map storage in the same layout.
struct CubeMapImage {
    int resolution = 0;
    std::vector<float> rgb;

    CubeMapView view() const { return {resolution, rgb}; }
    float* texel(CubeFace face, int i, int j) {
        return rgb.data() +
               ((std::size_t(face) * std::size_t(resolution) + std::size_t(j)) *
                    std::size_t(resolution) +
                std::size_t(i)) *
                   3;
    }
};

enum class CrossLayout { Horizontal, Vertical };

/// Splits a cross image (4×3 or 3×4 cells of R×R pixels) into a cube map. Throws
/// InvalidArgument when the image's size is not that of the layout.
CubeMapImage cubeFromCross(const RgbImageView& cross, CrossLayout layout);
/// Assembles a cross image from a cube map (cells outside the cross are black).
std::vector<float> crossFromCube(const CubeMapView& cube, CrossLayout layout, int& width,
                                 int& height);

/// An R×R cube map of `radiance(direction)` (unit directions): each texel the solid-angle-
/// weighted mean of `superSamples`² samples at its sub-texels' centres (a box filter over it).
CubeMapImage cubeFromFunction(int resolution, int superSamples, const std::function<glm::dvec3(const glm::dvec3&)>& radiance);
/// Resamples a lat-long image into an R×R cube map: cubeFromFunction of its bilinear lookups.
CubeMapImage cubeFromLatLong(const RgbImageView& latLong, int resolution, int superSamples);

/// Slow reference projection in double, every weight recomputed per call: the midpoint rule
/// Σ_t L_t Y_i(ω_t) Ω_t with its error on constants removed (Note [Constant-preserving
/// weights] in cubemap.cpp), so that a constant map projects exactly to its DC term.
RadianceSH projectCubeMapReference(int order, const CubeMapView& cube);

/// Projection of 6×R×R cube maps onto order-n SH as one matrix product with a table of
/// per-texel basis × solid-angle weights built once (Note [Projection table]).
class CubeProjection {
public:
    CubeProjection(int order, int resolution);

    int order() const { return mOrder; }
    int resolution() const { return mResolution; }

    /// Projects `cube` (resolution must match) into `out` (re-shaped to this order).
    void project(const CubeMapView& cube, RadianceSH& out) const;
    RadianceSH project(const CubeMapView& cube) const;
    /// The same from planar channels, 6R² floats each in the face-major texel order (what a
    /// renderer can produce directly, saving the de-interleave).
    void projectPlanar(std::span<const float> red, std::span<const float> green,
                       std::span<const float> blue, RadianceSH& out) const;

    /// The weight of texel `texel` (face-major index) for coefficient i.
    float weight(std::size_t texel, int i) const { return mWeights[std::size_t(i) * mTexels + texel]; }

private:
    int mOrder;
    int mResolution;
    std::size_t mTexels;         ///< 6R²
    std::vector<float> mWeights; ///< n² rows of 6R² floats (coefficient-major)
};

} // namespace nimbus::sh
