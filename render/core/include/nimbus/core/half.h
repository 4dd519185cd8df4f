// nimbus/core/half.h — IEEE 754 binary16 ("half") conversions, in standard C++ alone.
//
// floatToHalf rounds to the nearest half, ties to even, as the hardware conversions do
// (F16C's VCVTPS2PH with round-to-nearest, ARM's FCVT); overflow gives ±infinity, values
// below the smallest subnormal (2⁻²⁴) round to ±0 or to it, and a NaN stays a (quiet) NaN.
// halfToFloat is exact: every half is a float. A half keeps 11 significant bits (relative
// rounding error ≤ 2⁻¹¹ ≈ 0.049%) over 2⁻¹⁴ … 65504, subnormals below.
//
// Thread-safety: pure functions.
#pragma once

#include <bit>
#include <cstdint>

namespace nimbus {

inline constexpr float kHalfMax = 65504.0f;

inline std::uint16_t floatToHalf(float value) {
    const std::uint32_t f = std::bit_cast<std::uint32_t>(value);
    const std::uint32_t sign = (f >> 16) & 0x8000u;
    const std::uint32_t magnitude = f & 0x7fffffffu;
    if (magnitude >= 0x7f800000u) // infinity or NaN (quieted, its top payload bits kept)
        return std::uint16_t(sign | 0x7c00u | (magnitude > 0x7f800000u ? 0x0200u | ((magnitude >> 13) & 0x03ffu) : 0u));
    if (magnitude >= 0x477ff000u) return std::uint16_t(sign | 0x7c00u); // rounds to ≥ 65520: infinity
    if (magnitude < 0x38800000u) {                                     // below 2⁻¹⁴: a subnormal half (or zero)
        if (magnitude < 0x33000000u) return std::uint16_t(sign);        // below 2⁻²⁵: rounds to zero
        const std::uint32_t exponent = magnitude >> 23;
        const std::uint32_t mantissa = (magnitude & 0x007fffffu) | 0x00800000u; // the implicit bit
        const std::uint32_t shift = 126u - exponent;                           // 14 … 24 bits dropped
        const std::uint32_t kept = mantissa >> shift;
        const std::uint32_t rest = mantissa & ((1u << shift) - 1u), halfway = 1u << (shift - 1u);
        const std::uint32_t rounded = kept + (rest > halfway || (rest == halfway && (kept & 1u)) ? 1u : 0u);
        return std::uint16_t(sign | rounded); // a carry into bit 10 is the smallest normal, as it should be
    }
    // Normal: rebias the exponent (127 → 15) and round the 13 dropped bits to nearest even; a
    // carry out of the mantissa correctly increments the exponent.
    const std::uint32_t rebased = magnitude - 0x38000000u;
    const std::uint32_t rounded = (rebased + 0x0fffu + ((rebased >> 13) & 1u)) >> 13;
    return std::uint16_t(sign | rounded);
}

inline float halfToFloat(std::uint16_t half) {
    const std::uint32_t sign = std::uint32_t(half & 0x8000u) << 16;
    const std::uint32_t exponent = (half >> 10) & 0x1fu, mantissa = half & 0x03ffu;
    if (exponent == 0x1fu) return std::bit_cast<float>(sign | 0x7f800000u | (mantissa << 13)); // infinity, NaN
    if (exponent != 0) return std::bit_cast<float>(sign | ((exponent + 112u) << 23) | (mantissa << 13));
    // Subnormal or zero: mantissa · 2⁻²⁴, exact in float.
    const float magnitude = float(mantissa) * (1.0f / 16777216.0f);
    return sign ? -magnitude : magnitude;
}

} // namespace nimbus
