// Where a vertex's precompute rays start and which way they go (nimbus::prt internal: the
// transfer and the ground coupling cast the same rays).
#pragma once

#include <nimbus/core/constants.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/random.h>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include <cmath>
#include <cstdint>

#include <cstddef>
#include <span>
#include <vector>

namespace nimbus::prt {

inline constexpr double kCentroidNudge = 1e-3;

/// Each vertex's area-weighted centroid of its triangles (the vertex itself where it has none).
inline std::vector<glm::dvec3> vertexCentroids(std::span<const glm::vec3> positions, std::span<const glm::uvec3> triangles) {
    std::vector<glm::dvec3> sum(positions.size(), glm::dvec3(0.0));
    std::vector<double> area(positions.size(), 0.0);
    for (const glm::uvec3& t : triangles) {
        const glm::dvec3 a(positions[t.x]), b(positions[t.y]), c(positions[t.z]);
        const double A = 0.5 * glm::length(glm::cross(b - a, c - a));
        for (int k = 0; k < 3; ++k) {
            sum[t[k]] += A * (a + b + c) / 3.0;
            area[t[k]] += A;
        }
    }
    for (std::size_t v = 0; v < sum.size(); ++v) sum[v] = area[v] > 0.0 ? sum[v] / area[v] : glm::dvec3(positions[v]);
    return sum;
}

/// A vertex's rays start a thousandth of the way to the centroid of its triangles: off the
/// plane of a triangle that meets the vertex at a crease (an inside corner, welded or not),
/// which would otherwise block every direction at t = 0, while the directions into that
/// triangle stay blocked. Where the centroid lies below the tangent plane (a convex vertex),
/// the step keeps to the plane, so that it never goes under the surface.
inline glm::dvec3 rayOrigin(const glm::dvec3& position, const glm::dvec3& centroid, const glm::dvec3& normal) {
    glm::dvec3 nudge = kCentroidNudge * (centroid - position);
    const double below = glm::dot(nudge, normal);
    if (below < 0.0) nudge -= below * normal;
    return position + nudge;
}

/// The rotation that carries a vertex's hemisphere of directions about +Z to the vertex: its
/// normal's frame (Frame::fromZ), turned about the normal by an angle drawn from the seed and
/// the vertex's index, so that neighbouring vertices do not share one pattern.
inline glm::dmat3 vertexDirections(const glm::dvec3& normal, std::uint64_t seed, std::size_t vertex) {
    const double turn = 2.0 * kPi * SplitMix64(streamSeed(seed, vertex)).uniform();
    const double ct = std::cos(turn), st = std::sin(turn);
    return Frame::fromZ(normal).matrix() * glm::dmat3(glm::dvec3(ct, st, 0.0), glm::dvec3(-st, ct, 0.0), glm::dvec3(0.0, 0.0, 1.0));
}

} // namespace nimbus::prt
