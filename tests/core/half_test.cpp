// nimbus/core/half.h: the binary16 conversions against their definition — every half round
// trips, and floats round to the nearest half (ties to even) as a slow search over all halves
// finds it, with the documented overflow, underflow and NaN behaviour.
#include <nimbus/core/half.h>
#include <nimbus/core/random.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <vector>

using namespace nimbus;

namespace {
bool isNanHalf(std::uint16_t h) { return (h & 0x7c00u) == 0x7c00u && (h & 0x03ffu) != 0; }

// The nearest finite half to |x| by search over all of them (ties to the even pattern), or
// infinity from 65520 (half-way to the next power of two) on: the rule IEEE 754 states.
std::uint16_t nearestHalf(float x) {
    static const std::vector<double> values = [] {
        std::vector<double> v;
        for (std::uint32_t h = 0; h <= 0x7bffu; ++h) v.push_back(double(halfToFloat(std::uint16_t(h))));
        return v;
    }();
    const double a = std::abs(double(x));
    const std::uint16_t sign = std::signbit(x) ? 0x8000u : 0u;
    if (a >= 65520.0) return std::uint16_t(sign | 0x7c00u);
    const auto it = std::lower_bound(values.begin(), values.end(), a);
    if (it == values.end()) return std::uint16_t(sign | 0x7bffu);
    const std::uint32_t hi = std::uint32_t(it - values.begin());
    if (*it == a || hi == 0) return std::uint16_t(sign | hi);
    const std::uint32_t lo = hi - 1;
    const double dLo = a - values[lo], dHi = values[hi] - a;
    const std::uint32_t pick = dLo < dHi ? lo : dHi < dLo ? hi : (lo % 2 == 0 ? lo : hi);
    return std::uint16_t(sign | pick);
}
} // namespace

TEST(Half, EveryHalfRoundTrips) {
    for (std::uint32_t h = 0; h <= 0xffffu; ++h) {
        const float f = halfToFloat(std::uint16_t(h));
        if (isNanHalf(std::uint16_t(h))) {
            EXPECT_TRUE(std::isnan(f)) << h;
            EXPECT_TRUE(isNanHalf(floatToHalf(f))) << h;
        } else {
            ASSERT_EQ(floatToHalf(f), std::uint16_t(h)) << h;
        }
    }
}

TEST(Half, KnownValuesAndTheEdgesOfItsRange) {
    EXPECT_EQ(floatToHalf(1.0f), 0x3c00u);
    EXPECT_EQ(floatToHalf(-2.0f), 0xc000u);
    EXPECT_EQ(floatToHalf(kHalfMax), 0x7bffu);
    EXPECT_EQ(floatToHalf(65519.99f), 0x7bffu);                       // below half-way: the largest half
    EXPECT_EQ(floatToHalf(65520.0f), 0x7c00u);                        // half-way: ties to even, infinity
    EXPECT_EQ(floatToHalf(1e30f), 0x7c00u);
    EXPECT_EQ(floatToHalf(-INFINITY), 0xfc00u);
    EXPECT_EQ(floatToHalf(std::ldexp(1.0f, -14)), 0x0400u);           // the smallest normal
    EXPECT_EQ(floatToHalf(std::ldexp(1.0f, -24)), 0x0001u);           // the smallest subnormal
    EXPECT_EQ(floatToHalf(std::ldexp(1.0f, -25)), 0x0000u);           // half of it: ties to even, zero
    EXPECT_EQ(floatToHalf(std::ldexp(1.5f, -25)), 0x0001u);
    EXPECT_EQ(floatToHalf(std::ldexp(1.0f, -40)), 0x0000u);
    EXPECT_EQ(floatToHalf(-0.0f), 0x8000u);
    EXPECT_EQ(floatToHalf(1.0f + std::ldexp(1.0f, -11)), 0x3c00u);    // a tie: to the even 1.0
    EXPECT_EQ(floatToHalf(1.0f + 3 * std::ldexp(1.0f, -11)), 0x3c02u); // a tie: to the even 1 + 2⁻⁹
    EXPECT_EQ(floatToHalf(std::ldexp(1023.5f, -24)), 0x0400u);        // the largest subnormal rounds up into the normals
    EXPECT_TRUE(isNanHalf(floatToHalf(std::nanf(""))));
}

// 4 million floats, uniform over bit patterns from 2⁻³⁰ to 2¹⁷ and both signs, against the
// search; in the normal range the relative error is at most 2⁻¹¹ (half an ulp of 11 bits).
TEST(Half, RoundsToTheNearestHalfTiesToEven) {
    SplitMix64 rng(2024);
    const std::uint32_t lo = std::bit_cast<std::uint32_t>(std::ldexp(1.0f, -30)), hi = std::bit_cast<std::uint32_t>(std::ldexp(1.0f, 17));
    for (int i = 0; i < 4'000'000; ++i) {
        const std::uint32_t bits = (lo + std::uint32_t(rng.next() % (hi - lo))) | (i % 2 ? 0x80000000u : 0u);
        const float x = std::bit_cast<float>(bits);
        const std::uint16_t h = floatToHalf(x);
        ASSERT_EQ(h, nearestHalf(x)) << x;
        const float back = halfToFloat(h);
        if (std::abs(x) >= std::ldexp(1.0f, -14) && std::abs(x) <= kHalfMax) {
            ASSERT_LE(std::abs(double(back) - double(x)), std::ldexp(std::abs(double(x)), -11)) << x;
        }
    }
}
