// nimbus/core/sampling.h — the direction samplers every module draws from: one place for the
// maps from random numbers to directions, so that the bake, the references and the fields
// sample alike. Directions are unit vectors in world space; u, v ∈ [0, 1); φ is measured from
// the frame's x towards its y (core/frame.h).
//
// Thread-safety: pure functions (a SplitMix64 is the caller's, one per thread or block).
#pragma once

#include <nimbus/core/constants.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/random.h>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

namespace nimbus {

/// The equal-area map of the unit square onto the sphere: z = 1 − 2u, φ = 2πv (about +Z).
inline glm::dvec3 sphereFromSquare(double u, double v) {
    const double z = 1.0 - 2.0 * u;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = 2.0 * kPi * v;
    return {r * std::cos(phi), r * std::sin(phi), z};
}

/// One uniformly distributed direction: sphereFromSquare of two draws (u first).
inline glm::dvec3 uniformSphereDirection(SplitMix64& rng) {
    const double u = rng.uniform();
    const double v = rng.uniform();
    return sphereFromSquare(u, v);
}

/// Cosine-weighted hemisphere about frame.z from (u, v): a uniform disc (r = √u, φ = 2πv)
/// lifted to the hemisphere (Malley's method). Density cosθ/π.
inline glm::dvec3 cosineHemisphereDirection(const Frame& frame, double u, double v) {
    const double r = std::sqrt(u), phi = 2.0 * kPi * v;
    return glm::normalize(r * std::cos(phi) * frame.x + r * std::sin(phi) * frame.y + std::sqrt(std::max(0.0, 1.0 - u)) * frame.z);
}
/// The same from two draws of `rng` (u first) about the unit normal n.
inline glm::dvec3 cosineHemisphereDirection(const glm::dvec3& n, SplitMix64& rng) {
    const double u = rng.uniform(), v = rng.uniform();
    return cosineHemisphereDirection(Frame::fromZ(n), u, v);
}

/// A uniform direction in the cone of half-angle acos(cosMax) around the unit `axis`
/// (cos θ uniform in [cosMax, 1], then φ). Density 1 / (2π (1 − cosMax)).
inline glm::dvec3 uniformConeDirection(const glm::dvec3& axis, double cosMax, SplitMix64& rng) {
    const double cosT = 1.0 - rng.uniform() * (1.0 - cosMax);
    const double sinT = std::sqrt(std::max(0.0, 1.0 - cosT * cosT));
    const double phi = 2.0 * kPi * rng.uniform();
    const Frame f = Frame::fromZ(axis);
    return glm::normalize(sinT * std::cos(phi) * f.x + sinT * std::sin(phi) * f.y + cosT * axis);
}

/// The Henyey–Greenstein phase function of asymmetry g ∈ (−1, 1) at the cosine μ of the
/// scattering angle (between the light's direction of travel before and after): (1 − g²) /
/// (4π (1 + g² − 2gμ)^{3/2}), normalised over the sphere.
inline double henyeyGreenstein(double mu, double g) {
    const double d = 1.0 + g * g - 2.0 * g * mu;
    return (1.0 - g * g) / (4.0 * kPi * d * std::sqrt(d));
}

/// A direction drawn from the Henyey–Greenstein lobe about the unit `axis` (density
/// henyeyGreenstein(dot(result, axis), g)), by inverting its cumulative distribution in μ.
inline glm::dvec3 henyeyGreensteinDirection(const glm::dvec3& axis, double g, SplitMix64& rng) {
    const double u = rng.uniform(), v = rng.uniform();
    double mu;
    if (std::abs(g) < 1e-3) {
        mu = 1.0 - 2.0 * u;
    } else {
        const double q = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
        mu = std::clamp((1.0 + g * g - q * q) / (2.0 * g), -1.0, 1.0);
    }
    const double sinT = std::sqrt(std::max(0.0, 1.0 - mu * mu)), phi = 2.0 * kPi * v;
    const Frame f = Frame::fromZ(axis);
    return glm::normalize(sinT * std::cos(phi) * f.x + sinT * std::sin(phi) * f.y + mu * axis);
}

/// A Fibonacci lattice of n directions on the cap of half-angle β around +Z
/// (cos β = cosBeta), rotated by `spin` about the axis: low discrepancy with equal solid
/// angle per direction.
inline void fibonacciCapDirections(int n, double cosBeta, double spin, std::vector<glm::dvec3>& out) {
    out.resize(std::size_t(n));
    const double golden = kPi * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
        const double z = 1.0 - (i + 0.5) / n * (1.0 - cosBeta);
        const double s = std::sqrt(std::max(0.0, 1.0 - z * z)), phi = spin + golden * i;
        out[std::size_t(i)] = {s * std::cos(phi), s * std::sin(phi), z};
    }
}

} // namespace nimbus
