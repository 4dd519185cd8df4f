// nimbus/sh/windowing.h — windows against ringing (Gibbs) and non-negative reconstruction.
//
// A truncated SH expansion of a bright, small source rings: the reconstruction oscillates
// and goes negative away from the source. Windowing multiplies band l by w_l ∈ [0, 1]
// (Sloan, "Stupid SH Tricks", §4):
//     Hanning(W):  w_l = ½ (1 + cos(π l / W)) for l < W, 0 for l ≥ W
//     Lanczos(W):  w_l = sinc(π l / W) = sin(π l/W)/(π l/W) for l < W, 0 for l ≥ W (w_0 = 1)
// windowNonNegative() finds the weakest heat-kernel window w_l = exp(−λ l(l+1)) (a
// Gaussian-like low-pass that minimises the Laplacian, never negative itself) that keeps
// the reconstruction ≥ 0 at every given test direction, by bracketing and bisection on λ.
//
// Thread-safety: pure functions.
#pragma once

#include <nimbus/sh/coeffs.h>

#include <glm/vec3.hpp>

#include <span>
#include <vector>

namespace nimbus::sh {

enum class WindowKind { Hanning, Lanczos };

/// Per-band weights w_0 … w_order−1 of a window of width W > 0.
std::vector<double> windowWeights(WindowKind kind, double width, int order);
/// Heat-kernel weights exp(−λ l(l+1)).
std::vector<double> heatKernelWeights(double lambda, int order);

template <typename Tag>
ShRgb<Tag> applyWindow(const ShRgb<Tag>& in, std::span<const double> bandWeights) {
    ShRgb<Tag> out = in;
    for (std::size_t i = 0; i < out.size(); ++i) out[i] *= bandWeights[std::size_t(bandOf(int(i)))];
    return out;
}

/// `count` near-uniform test directions (Fibonacci lattice on the sphere; deterministic).
std::vector<glm::dvec3> fibonacciSphere(int count);

/// Minimum of the reconstruction of one channel over `dirs`.
double minimumOnDirections(int order, std::span<const double> coeffs,
                           std::span<const glm::dvec3> dirs);
/// Per-channel minimum of an RGB expansion over `dirs`.
template <typename Tag>
glm::dvec3 minimumOnDirections(const ShRgb<Tag>& sh, std::span<const glm::dvec3> dirs) {
    glm::dvec3 m(0.0);
    for (int c = 0; c < 3; ++c) m[c] = minimumOnDirections(sh.order(), sh.channel(c), dirs);
    return m;
}

struct NonNegativeWindow {
    double lambda = 0.0;         ///< 0 when the input was already non-negative
    std::vector<double> weights; ///< exp(−λ l(l+1)) per band
};
/// The smallest λ (to a relative 1e-3) such that every channel's windowed reconstruction is
/// ≥ 0 on all `dirs`. Throws InvalidArgument when a channel's DC term is negative (no
/// window can help then).
NonNegativeWindow windowNonNegative(const RadianceSH& sh, std::span<const glm::dvec3> dirs);

} // namespace nimbus::sh
