# Google Benchmark programs, built as build/bin/bench_<module>. Each compares against a
# baseline measured in the same run, so the figures in docs/benchmarks.md are ratios.
add_executable(bench_sh bench_sh.cpp)
target_link_libraries(bench_sh PRIVATE nimbus::sh benchmark::benchmark)
nimbus_target_warnings(bench_sh)
