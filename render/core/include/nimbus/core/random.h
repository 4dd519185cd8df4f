// nimbus/core/random.h — the one random-number generator nimbus uses.
//
// SplitMix64 (Steele, Lea & Flood 2014): tiny, fast, statistically sound for Monte Carlo,
// and — unlike the standard <random> distributions, whose output is implementation-defined —
// the same on every platform and compiler. Parallel code never shares a generator: each
// block of work seeds its own with streamSeed(seed, blockIndex), so results do not depend on
// how many threads ran the blocks.
//
// Thread-safety: a generator is a plain value; use one per thread or per block.
#pragma once

#include <cstdint>

namespace nimbus {

class SplitMix64 {
public:
    explicit constexpr SplitMix64(std::uint64_t seed) : mState(seed) {}

    constexpr std::uint64_t next() {
        std::uint64_t z = (mState += 0x9e3779b97f4a7c15ull);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        return z ^ (z >> 31);
    }
    /// Uniform in [0, 1) with 53 random bits.
    constexpr double uniform() { return double(next() >> 11) * 0x1.0p-53; }

private:
    std::uint64_t mState;
};

/// An independent seed for block `index` of a computation seeded with `seed`.
constexpr std::uint64_t streamSeed(std::uint64_t seed, std::uint64_t index) {
    SplitMix64 a(seed ^ 0x5851f42d4c957f2dull);
    const std::uint64_t s = a.next();
    SplitMix64 b(s + index * 0x9e3779b97f4a7c15ull);
    return b.next();
}

} // namespace nimbus
