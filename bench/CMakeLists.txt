# Google Benchmark programs, built as build/bin/bench_<module>. Each compares against a
# baseline measured in the same run, so the figures in docs/benchmarks.md are ratios.
add_executable(bench_sh bench_sh.cpp)
target_link_libraries(bench_sh PRIVATE nimbus::sh benchmark::benchmark)
nimbus_target_warnings(bench_sh)

add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE nimbus::cubemap nimbus::scene embree benchmark::benchmark)
target_compile_definitions(bench_render PRIVATE NIMBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
nimbus_target_warnings(bench_render)

add_executable(bench_bake bench_bake.cpp)
target_link_libraries(bench_bake PRIVATE nimbus::bake nimbus::scene embree TBB::tbb benchmark::benchmark)
target_compile_definitions(bench_bake PRIVATE NIMBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
nimbus_target_warnings(bench_bake)

add_executable(bench_prt bench_prt.cpp)
target_link_libraries(bench_prt PRIVATE nimbus::prt_runtime nimbus::runtime benchmark::benchmark)
target_include_directories(bench_prt PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
nimbus_target_warnings(bench_prt)

add_executable(bench_prt_bake bench_prt_bake.cpp)
target_link_libraries(bench_prt_bake PRIVATE nimbus::prt nimbus::scene embree TBB::tbb benchmark::benchmark)
target_compile_definitions(bench_prt_bake PRIVATE NIMBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
nimbus_target_warnings(bench_prt_bake)

add_executable(bench_runtime bench_runtime.cpp)
target_link_libraries(bench_runtime PRIVATE nimbus::runtime benchmark::benchmark)
target_include_directories(bench_runtime PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
nimbus_target_warnings(bench_runtime)

# The batch kernel against the scalar path, GLM and the runtime only (also built by the
# runtime-only builds, where Google Benchmark is not: the aarch64 check under qemu).
# The same bake in several encodings: load, speed, and change at a million points.
add_executable(encoding_study encoding_study.cpp)
target_link_libraries(encoding_study PRIVATE nimbus::runtime)
nimbus_target_warnings(encoding_study)

add_executable(runtime_ratio runtime_ratio.cpp)
target_link_libraries(runtime_ratio PRIVATE nimbus::runtime)
target_include_directories(runtime_ratio PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
nimbus_target_warnings(runtime_ratio)

# Accuracy study (not a Google Benchmark): a dynamic sphere moving through the level against
# the reference integrator (docs/benchmarks.md).
add_executable(study_dynamic study_dynamic.cpp)
target_link_libraries(study_dynamic PRIVATE nimbus::runtime nimbus::bake nimbus::reference nimbus::cubemap nimbus::scene TBB::tbb)
target_compile_definitions(study_dynamic PRIVATE NIMBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
nimbus_target_warnings(study_dynamic)

add_executable(bench_volume bench_volume.cpp)
target_link_libraries(bench_volume PRIVATE nimbus::cloud TBB::tbb benchmark::benchmark)
target_include_directories(bench_volume PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_compile_definitions(bench_volume PRIVATE NIMBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
nimbus_target_warnings(bench_volume)

add_executable(bench_fields bench_fields.cpp)
target_link_libraries(bench_fields PRIVATE nimbus::fields nimbus::reference nimbus::image nimbus::scene TBB::tbb benchmark::benchmark)
target_include_directories(bench_fields PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_compile_definitions(bench_fields PRIVATE NIMBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
nimbus_target_warnings(bench_fields)

# How well a PRT object placed in a bake is lit, against the path tracer (docs/benchmarks.md, "PRT").
add_executable(study_prt study_prt.cpp)
target_link_libraries(study_prt PRIVATE nimbus::prt nimbus::prt_runtime nimbus::runtime nimbus::reference nimbus::fields nimbus::scene nimbus::sh TBB::tbb)
target_compile_definitions(study_prt PRIVATE NIMBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
nimbus_target_warnings(study_prt)
