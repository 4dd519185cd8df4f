// Machine limits measured in the benchmark's own run, so that figures are ratios: one core's
// streaming-read bandwidth and FMA peak, and the Google Benchmark cases that report them.
#pragma once

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace nimbus::bench {

using V = float __attribute__((vector_size(32)));

__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
inline float streamSum(const float* data, std::size_t n) {
    V acc[4] = {};
    for (std::size_t i = 0; i + 32 <= n; i += 32)
        for (int j = 0; j < 4; ++j) {
            V x;
            __builtin_memcpy(&x, data + i + 8 * std::size_t(j), sizeof(V));
            acc[j] += x;
        }
    V s = acc[0] + acc[1] + acc[2] + acc[3];
    float t = 0.0f;
    for (int l = 0; l < 8; ++l) t += s[l];
    return t;
}

__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
inline float fmaChains(std::int64_t rounds, float seed) {
    V acc[12];
    for (int j = 0; j < 12; ++j) acc[j] = V{} + (seed + float(j));
    const V a = V{} + 0.999999f, b = V{} + 1e-7f;
    for (std::int64_t r = 0; r < rounds; ++r)
        for (int j = 0; j < 12; ++j) acc[j] = acc[j] * a + b; // contracted to FMA
    V s{};
    for (int j = 0; j < 12; ++j) s += acc[j];
    return s[0] + s[7];
}

// The same with 512-bit vectors, where the CPU has AVX-512 (else 0): the peak of the runtime's
// 16-lane blocks. Compiled for x86-64-v4 alone and called only after a CPU check.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
using V16 = float __attribute__((vector_size(64)));
#if defined(__clang__)
__attribute__((target("arch=x86-64-v4"), min_vector_width(512)))
#else
__attribute__((target("arch=x86-64-v4")))
#endif
inline float fmaChains512(std::int64_t rounds, float seed) {
    V16 acc[12];
    for (int j = 0; j < 12; ++j) acc[j] = V16{} + (seed + float(j));
    const V16 a = V16{} + 0.999999f, b = V16{} + 1e-7f;
    for (std::int64_t r = 0; r < rounds; ++r)
        for (int j = 0; j < 12; ++j) acc[j] = acc[j] * a + b;
    V16 s{};
    for (int j = 0; j < 12; ++j) s += acc[j];
    return s[0] + s[15];
}
inline bool hasAvx512() { return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl"); }
#else
inline float fmaChains512(std::int64_t, float) { return 0.0f; }
inline bool hasAvx512() { return false; }
#endif

/// Measured once per run: one core's streaming-read bandwidth [B/s] and FMA peak [FLOP/s].
inline double bandwidth() {
    static const double bw = [] {
        std::vector<float> big(std::size_t(64) << 20, 1.0f); // 256 MB
        benchmark::DoNotOptimize(streamSum(big.data(), big.size()));
        double best = 0.0;
        for (int r = 0; r < 5; ++r) {
            const auto t0 = std::chrono::steady_clock::now();
            benchmark::DoNotOptimize(streamSum(big.data(), big.size()));
            const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            best = std::max(best, double(big.size() * sizeof(float)) / s);
        }
        return best;
    }();
    return bw;
}

// The best of five runs of `chains` (12 FMA chains of `lanes` floats) [FLOP/s].
inline double bestFmaRate(float (*chains)(std::int64_t, float), int lanes) {
    const std::int64_t rounds = 20'000'000;
    double best = 0.0;
    for (int r = 0; r < 5; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        benchmark::DoNotOptimize(chains(rounds, float(r)));
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        best = std::max(best, double(rounds) * 12 * lanes * 2 / s);
    }
    return best;
}

inline double flopPeak() {
    static const double peak = bestFmaRate(fmaChains, 8);
    return peak;
}

/// The FMA peak with 512-bit vectors [FLOP/s], or 0 without AVX-512.
inline double flopPeak512() {
    static const double peak = hasAvx512() ? bestFmaRate(fmaChains512, 16) : 0.0;
    return peak;
}

inline void BM_MemoryBandwidth(benchmark::State& state) {
    std::vector<float> big(std::size_t(64) << 20, 1.0f);
    for (auto _ : state) benchmark::DoNotOptimize(streamSum(big.data(), big.size()));
    state.SetBytesProcessed(state.iterations() * std::int64_t(big.size() * sizeof(float)));
}

inline void BM_FmaPeak(benchmark::State& state) {
    const std::int64_t rounds = 1'000'000;
    for (auto _ : state) benchmark::DoNotOptimize(fmaChains(rounds, 1.0f));
    state.counters["FLOPs"] = benchmark::Counter(double(state.iterations()) * double(rounds) * 12 * 8 * 2, benchmark::Counter::kIsRate);
}

// The 512-bit peak, where the CPU has AVX-512 (skipped otherwise).
inline void BM_FmaPeak512(benchmark::State& state) {
    if (!hasAvx512()) {
        state.SkipWithError("no AVX-512 on this CPU");
        return;
    }
    const std::int64_t rounds = 1'000'000;
    for (auto _ : state) {
        float seed = 1.0f;
        benchmark::DoNotOptimize(seed); // else the call, a pure function of constants, leaves the loop
        benchmark::DoNotOptimize(fmaChains512(rounds, seed));
    }
    state.counters["FLOPs"] = benchmark::Counter(double(state.iterations()) * double(rounds) * 12 * 16 * 2, benchmark::Counter::kIsRate);
}

} // namespace nimbus::bench
