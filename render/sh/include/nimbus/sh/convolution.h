// nimbus/sh/convolution.h — convolution with zonal kernels; irradiance from radiance.
//
// Convolving f with a kernel k(cos γ) that is symmetric about the receiving direction
// scales each band: (k ⋆ f)_l,m = Λ_l f_l,m with Λ_l = 2π ∫₋₁¹ k(t) P_l(t) dt (the Funk–Hecke
// theorem). For the clamped cosine k(t) = max(0, t) this is Ramamoorthi & Hanrahan's Â_l
// ("An Efficient Representation for Irradiance Environment Maps", SIGGRAPH 2001, eq. 8):
//     Â_0 = π, Â_1 = 2π/3, Â_l = 0 for odd l > 1,
//     Â_l = 2π (−1)^(l/2−1) / ((l+2)(l−1)) · l! / (2^l ((l/2)!)²) for even l,
// computed here without factorials through ∫₀¹ tˢ P_l(t) dt = (s−l+2)/(s+l+1) ∫₀¹ tˢ P_l−2(t) dt,
// which holds at every order.
//
// E(n) = ∫ L(ω) max(0, n·ω) dω [W·m⁻²] for unit n; IrradianceSH holds its coefficients.
//
// Thread-safety: pure functions.
#pragma once

#include <nimbus/sh/coeffs.h>

#include <glm/vec3.hpp>

#include <span>
#include <vector>

namespace nimbus::sh {

/// ∫₀¹ tˢ P_l(t) dt for real s > −1 (the clamped-power moment used by every kernel here).
double clampedPowerLegendreMoment(double s, int l);

/// Â_l of the clamped cosine (Ramamoorthi–Hanrahan), for any l ≥ 0.
double clampedCosineCoefficient(int l);

/// Λ_l of the normalised Phong lobe k(t) = (s+1)/(2π) · max(0, t)^s, which integrates to 1
/// over the sphere (so Λ_0 = 1): Λ_l = (s+1) ∫₀¹ tˢ P_l(t) dt. s ≥ 0.
double phongLobeCoefficient(double exponent, int l);

/// Irradiance SH from radiance SH: E_l,m = Â_l L_l,m.
IrradianceSH irradianceFromRadiance(const RadianceSH& radiance);
/// E(n) evaluated from irradiance SH (n of any length, normalised inside).
glm::dvec3 evalIrradiance(const IrradianceSH& irradiance, const glm::dvec3& normal);
/// E(n) straight from radiance SH.
glm::dvec3 irradiance(const RadianceSH& radiance, const glm::dvec3& normal);

} // namespace nimbus::sh
