// nimbus/sh/projection.h — projecting functions, sample sets and images onto SH.
//
// Every projector returns c_i ≈ ∫ f(ω) Y_i(ω) dω over the unit sphere (Y_i as in
// nimbus/sh/basis.h). Which quadrature each uses, and so what error it carries:
//   * projectSamples: a weighted sum Σ w_k f_k Y_i(ω_k) over caller-given samples;
//   * projectMonteCarlo / projectStratified: uniform sphere samples, weight 4π/N (error
//     O(N^−½), or O(N^−¾) for smooth f when jittered on a grid of strata);
//   * projectQuadrature: Gauss–Legendre in cos θ × uniform φ, exact (to rounding) for band
//     limited f whose degree the rule covers (see SphereQuadrature);
//   * projectLatLong: pixel centres weighted by each row's exact solid angle
//     (2π/W)(cos θ_top − cos θ_bottom), so a constant image projects exactly;
//   * projectAngularMap: Debevec's angular map, per-pixel solid angle from a 4×4 sub-pixel
//     integration of dω = π sin(πr)/r du dv inside the disc;
//   * cube maps: nimbus/sh/cubemap.h.
// Random sampling is deterministic for a given seed (SplitMix64, identical everywhere).
//
// Thread-safety: all functions are pure.
#pragma once

#include <nimbus/sh/coeffs.h>
#include <nimbus/sh/image_view.h>

#include <nimbus/core/random.h>

#include <glm/vec3.hpp>

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace nimbus::sh {

using RadianceFunction = std::function<glm::dvec3(const glm::dvec3& dirWS)>;
using ScalarFunction = std::function<double(const glm::dvec3& dirWS)>;

struct RadianceSample {
    glm::dvec3 dir;      ///< direction (normalised inside)
    glm::dvec3 radiance; ///< RGB value at dir
    double weight;       ///< quadrature weight in steradians
};

RadianceSH projectSamples(int order, std::span<const RadianceSample> samples);

/// `count` uniformly distributed directions on the sphere (deterministic for `seed`).
std::vector<glm::dvec3> uniformSphereDirections(int count, std::uint64_t seed);
/// `strata`² directions, one jittered sample in each cell of an equal-area grid
/// (cos θ × φ) over the sphere.
std::vector<glm::dvec3> stratifiedSphereDirections(int strata, std::uint64_t seed);

RadianceSH projectMonteCarlo(int order, const RadianceFunction& f, int sampleCount,
                             std::uint64_t seed);
RadianceSH projectStratified(int order, const RadianceFunction& f, int strata,
                             std::uint64_t seed);

/// A product quadrature rule on the sphere: Gauss–Legendre nodes in z = cos θ (about +Z)
/// times `2·nodes` uniform azimuths. It integrates exactly every polynomial in (x, y, z) of
/// degree ≤ 2·nodes − 1, so the product of three SH of bands ≤ L needs nodes ≥ (3L+1)/2.
struct SphereQuadrature {
    std::vector<glm::dvec3> dirs;
    std::vector<double> weights; ///< sum to 4π
};
SphereQuadrature sphereQuadrature(int nodes);
/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on the Legendre recurrence).
void gaussLegendre(int n, std::vector<double>& nodes, std::vector<double>& weights);

RadianceSH projectQuadrature(int order, const RadianceFunction& f, int nodes);
std::vector<double> projectQuadrature(int order, const ScalarFunction& f, int nodes);

RadianceSH projectLatLong(int order, const RgbImageView& image);
RadianceSH projectAngularMap(int order, const RgbImageView& image);

} // namespace nimbus::sh
