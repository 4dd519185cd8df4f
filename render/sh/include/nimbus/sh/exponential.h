// nimbus/sh/exponential.h — exp* and log* in the order-n SH product algebra (Ren et al. 2006,
// "Real-time Soft Shadows in Dynamic Scenes using Spherical Harmonic Exponentiation").
//
// With the truncated product a * b of sh::TripleProduct, exp*(f) = Σ f^k / k! — the SH of
// e^f as far as order-n products can say — and log* is its inverse. Shadow fields sum the
// blockers' log-visibility vectors and exponentiate once (nimbus/fields/shadow_field.h).
// Coefficient vectors are plain doubles in the index order of nimbus/sh/basis.h.
//
// Thread-safety: both functions are reentrant (expStar keeps per-thread scratch).
#pragma once

#include <nimbus/sh/product.h>

#include <span>

namespace nimbus::sh {

/// exp*(f) by DC isolation and scaling and squaring (Note [exp*] in exponential.cpp).
/// `f` and `out` hold at least order² values (InvalidArgument otherwise); they may not alias.
void expStar(const TripleProduct& product, std::span<const double> f, std::span<double> out);

/// log*(g): the f with exp*(f) = g (g the SH of a positive function), by Newton's method from
/// `initial`; returns the best iterate when Newton stalls. `out` may alias `initial`.
void logStar(const TripleProduct& product, std::span<const double> g, std::span<const double> initial, std::span<double> out);

} // namespace nimbus::sh
