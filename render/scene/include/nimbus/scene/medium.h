// nimbus/scene/medium.h — participating media in a scene: fog (docs/scene-format.md "media").
//
// A medium fills a box: homogeneous, with an extinction coefficient σ_t [1/m] (grey), or
// heterogeneous, with σ_t per voxel of a grid (an OpenVDB fog volume); and a single-scattering
// albedo σ_s/σ_t per channel and the Henyey–Greenstein phase's asymmetry g. Media may
// overlap; where they do, their extinctions and scatterings add. The box is axis-aligned in
// the medium's own frame, which is the world's unless the scene places a grid by a
// `transform` (any invertible affine map: rotated, scaled, sheared); σ_t is per metre of the
// world whatever the map, so a placed grid's voxels keep their extinction, not their optical
// depth, when scaled.
//
// A MediumRay is the media along one ray, o + t·d (d unit, t in metres), as a piecewise
// constant extinction (a grid's voxels crossed by a 3D DDA, Amanatides and Woo 1987): its
// optical depth τ(t) = ∫₀ᵗ σ_t is exact, so transmittance is exact and free-flight distances
// are drawn by inverting τ, not by tracking.
//
// The probe bake does not model media (a fog is lit by the probes as a thin medium); the
// reference path tracer does (nimbus/reference/path_tracer.h), which is how the cost of that
// approximation is measured.
//
// Thread-safety: a MediumRay is a value; the functions are reentrant.
#pragma once

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace nimbus::scene {

/// A heterogeneous medium's voxels: σ_t per voxel, each constant over its cube (nearest voxel),
/// so that a ray's optical depth through them is exact, voxel by voxel.
struct MediumGrid {
    glm::ivec3 dims{0};
    glm::dvec3 lo{0.0};        ///< the minimum corner of voxel (0, 0, 0) [m]
    double voxelSize = 1.0;    ///< [m]
    std::vector<float> sigma;  ///< σ_t [1/m] per voxel, x fastest, then y, then z

    std::size_t index(const glm::ivec3& v) const {
        return std::size_t(v.x) + std::size_t(dims.x) * (std::size_t(v.y) + std::size_t(dims.y) * std::size_t(v.z));
    }
    /// σ_t of the voxel holding p; 0 outside the grid.
    double sigmaAt(const glm::dvec3& p) const;
};

struct Medium {
    std::string name;
    glm::dvec3 lo{0.0}, hi{0.0}; ///< the box [m] in the medium's own frame (a grid's bounds)
    double density = 0.0;        ///< extinction coefficient σ_t [1/m], ≥ 0 (a grid's largest)
    glm::dvec3 albedo{0.0};      ///< σ_s/σ_t per channel, each in [0, 1]
    double g = 0.0;              ///< Henyey–Greenstein asymmetry, −1 < g < 1
    /// `"type": "vdb"`: σ_t per voxel, from an OpenVDB float grid times its density scale; null
    /// for a homogeneous box.
    std::shared_ptr<const MediumGrid> grid;
    std::filesystem::path file; ///< vdb: the file it came from (for messages)
    /// The medium's frame: world = localToWorld · local. Identity unless `placed`.
    glm::dmat4 localToWorld{1.0}, worldToLocal{1.0};
    bool placed = false;

    glm::dvec3 toLocal(const glm::dvec3& p) const { return placed ? glm::dvec3(worldToLocal * glm::dvec4(p, 1.0)) : p; }
    /// Corner c of the box in the world (bit 0: x = hi, bit 1: y, bit 2: z).
    glm::dvec3 corner(int c) const {
        const glm::dvec3 q(c & 1 ? hi.x : lo.x, c & 2 ? hi.y : lo.y, c & 4 ? hi.z : lo.z);
        return placed ? glm::dvec3(localToWorld * glm::dvec4(q, 1.0)) : q;
    }
    bool containsLocal(const glm::dvec3& p) const {
        return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
    }
    bool contains(const glm::dvec3& world) const { return containsLocal(toLocal(world)); }
    /// σ_t at a world point p [1/m]: 0 outside the box.
    double extinctionAt(const glm::dvec3& world) const {
        const glm::dvec3 p = toLocal(world);
        if (!containsLocal(p)) return 0.0;
        return grid ? grid->sigmaAt(p) : density;
    }
};

/// Most media a scene may declare (a MediumRay names them in a 64-bit mask).
inline constexpr std::size_t kMaxMedia = 64;

/// The media along a ray o + t·d, t in [0, tMax].
class MediumRay {
public:
    MediumRay(std::span<const Medium> media, const glm::dvec3& origin, const glm::dvec3& unitDir,
              double tMax = std::numeric_limits<double>::infinity());

    bool empty() const { return mBreaks.empty(); }
    /// τ(t) = ∫₀ᵗ σ_t along the ray (t clamped to [0, tMax]).
    double opticalDepth(double t) const;
    double opticalDepth() const { return mTotal; } ///< τ(tMax)
    /// Where the optical depth reaches tau: the distance t at which τ(t) = tau (+∞ when
    /// τ(tMax) < tau) and the media (bit i: media[i]) that fill the ray there.
    struct Collision {
        double t = std::numeric_limits<double>::infinity();
        std::uint64_t media = 0;
    };
    Collision distanceAt(double tau) const;

private:
    struct Break {
        double t;     ///< where this piece starts
        double sigma; ///< extinction up to the next break
        double tau;   ///< optical depth at t
        std::uint64_t media; ///< up to the next break (bit i: media[i])
    };
    std::vector<Break> mBreaks; ///< ascending t; the last has sigma 0
    double mTotal = 0.0;
};

/// Σ σ_t of the media containing p [1/m].
double extinctionAt(std::span<const Medium> media, const glm::dvec3& p);

} // namespace nimbus::scene
