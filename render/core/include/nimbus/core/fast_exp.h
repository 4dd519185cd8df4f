// nimbus/core/fast_exp.h — an exponential in plain arithmetic, for loops that must vectorise.
//
// libm's expf is a call per value, so a loop that calls it runs one value at a time. This one
// is Cody–Waite range reduction and Cephes's degree-6 polynomial, written so that GCC and clang
// vectorise it: e^{−t} = 2^{−n} e^{−r}, n = round(t / ln 2) (by the 1.5 · 2^23 trick), r
// reduced with ln 2 in two parts, 2^{−n} built in the exponent bits. Within 2 ulp of the
// correctly rounded value on [0, 87] (tests/core: measured over 10⁶ arguments).
#pragma once

#include <cstdint>
#include <cstring>

namespace nimbus {

/// e^{−t} for t ≥ 0: exactly 1 at t = 0; 0 from t = 87 on (where e^{−t} < 2^{−125}), so no
/// denormal ever comes out. Negative t is taken as 0 and NaN as 87: the callers' t is an
/// optical depth, and the clamps keep the integer conversion defined for every input.
inline float expNegative(float t) {
    const float x = -(t < 87.0f ? (t > 0.0f ? t : 0.0f) : 87.0f);
    const float n = (x * 1.44269504088896341f + 12582912.0f) - 12582912.0f; // round to nearest
    const float r = (x - n * 0.693359375f) - n * -2.12194440e-4f;           // x − n ln 2, |r| ≤ ln 2 / 2
    float p = 1.9875691500e-4f;
    p = p * r + 1.3981999507e-3f;
    p = p * r + 8.3334519073e-3f;
    p = p * r + 4.1665795894e-2f;
    p = p * r + 1.6666665459e-1f;
    p = p * r + 5.0000001201e-1f;
    p = p * (r * r) + r + 1.0f;
    const std::int32_t bits = (std::int32_t(n) + 127) * (std::int32_t(1) << 23);
    float scale;
    std::memcpy(&scale, &bits, sizeof scale);
    return t >= 87.0f ? 0.0f : p * scale;
}

} // namespace nimbus
