// nimbus/core/frame.h — an orthonormal, right-handed frame (x, y, z) in world space: the one
// way nimbus builds local coordinates around a direction.
//
//   Frame::fromZ(z)      any frame with the given z: Duff et al. 2017, "Building an
//                        Orthonormal Basis, Revisited" (branchless, continuous but for the
//                        sign of z.z). What samplers use: the orientation about z is arbitrary.
//   Frame::fromZX(z, x)  the frame whose x is `xHint` made orthogonal to z (Gram–Schmidt):
//                        for frames that must line up with something (a cube face's right).
//
// Both take a unit z. toLocal/toWorld map vectors; matrix() has the axes as columns
// (worldFromLocal). Debug builds check orthonormality on construction.
//
// Thread-safety: a plain value.
#pragma once

#include <nimbus/core/error.h>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include <cassert>
#include <cmath>
#include <string>

namespace nimbus {

struct Frame {
    glm::dvec3 x{1, 0, 0}, y{0, 1, 0}, z{0, 0, 1};

    static Frame fromZ(const glm::dvec3& z) {
        const double sign = std::copysign(1.0, z.z);
        const double a = -1.0 / (sign + z.z);
        const double b = z.x * z.y * a;
        return checked({glm::dvec3(1.0 + sign * z.x * z.x * a, sign * b, -sign * z.x), glm::dvec3(b, sign + z.y * z.y * a, -z.y), z});
    }
    static Frame fromZX(const glm::dvec3& z, const glm::dvec3& xHint) {
        const glm::dvec3 x = glm::normalize(xHint - glm::dot(xHint, z) * z);
        return checked({x, glm::cross(z, x), z});
    }

    glm::dvec3 toWorld(const glm::dvec3& local) const { return local.x * x + local.y * y + local.z * z; }
    glm::dvec3 toLocal(const glm::dvec3& world) const { return {glm::dot(world, x), glm::dot(world, y), glm::dot(world, z)}; }
    /// worldFromLocal: the axes as columns.
    glm::dmat3 matrix() const { return glm::dmat3(x, y, z); }

private:
    static Frame checked(const Frame& f) {
        assert(std::abs(glm::dot(f.x, f.y)) < 1e-9 && std::abs(glm::dot(f.y, f.z)) < 1e-9 && std::abs(glm::dot(f.x, f.z)) < 1e-9 &&
               std::abs(glm::dot(glm::cross(f.x, f.y), f.z) - 1.0) < 1e-9 && "nimbus::Frame: expected a unit z");
        return f;
    }
};

/// A camera's axes looking from `eye` at `target`: forward, right = forward × up (unit) and
/// up = right × forward. The up hint is +Y unless the view is within 2.6° of it (looking
/// straight up or down), where it becomes −Z, so every view direction has a valid frame.
struct ViewFrame {
    glm::dvec3 forward, right, up;
};
/// The one camera frame every renderer and viewer uses. Throws nimbus::InvalidArgument
/// (naming `who`) when eye and target coincide or are not finite.
inline ViewFrame lookAt(const glm::dvec3& eye, const glm::dvec3& target, const char* who) {
    const glm::dvec3 d = target - eye;
    const double len = glm::length(d);
    if (!(len > 0.0) || !std::isfinite(len))
        NIMBUS_THROW(InvalidArgument(std::string(who) + ": camera: expected distinct, finite eye and target points"));
    ViewFrame v;
    v.forward = d / len;
    const glm::dvec3 hint = std::abs(v.forward.y) > 0.999 ? glm::dvec3(0, 0, -1) : glm::dvec3(0, 1, 0);
    v.right = glm::normalize(glm::cross(v.forward, hint));
    v.up = glm::cross(v.right, v.forward);
    return v;
}

} // namespace nimbus
