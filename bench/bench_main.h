// The `main` every nimbus benchmark program shares: a named study flag (an accuracy or
// speed table printed instead of the benchmarks), else Google Benchmark's own arguments.
#pragma once

#include <benchmark/benchmark.h>

#include <cstring>
#include <type_traits>

namespace nimbus::bench {

/// Runs `study()` (void, or returning an exit status) when argv holds `studyFlag` (e.g.
/// "--table"), else the registered benchmarks.
template <typename Study>
int benchMain(int argc, char** argv, const char* studyFlag, Study&& study) {
    for (int i = 1; i < argc; ++i)
        if (std::strcmp(argv[i], studyFlag) == 0) {
            if constexpr (std::is_void_v<decltype(study())>) {
                study();
                return 0;
            } else {
                return study();
            }
        }
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}

} // namespace nimbus::bench
