# The .nprobe loader's fuzz target, two ways:
#  * inside the nimbus build (any compiler): make_seeds writes the seed corpus and
#    fuzz_replay runs it and tests/fuzz/regressions/ through the target (ctest fuzz.replay;
#    under NIMBUS_SANITIZE with ASan/UBSan);
#  * standalone with clang (tools/fuzz.sh): `cmake -S tests/fuzz -B build-fuzz
#    -DCMAKE_CXX_COMPILER=clang++` builds fuzz_probe_file with -fsanitize=fuzzer,address,
#    undefined from the loader's and the runtime's sources (GLM and std only).
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.25)
  project(nimbus_fuzz LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  find_package(glm REQUIRED)
  set(root ${CMAKE_CURRENT_SOURCE_DIR}/../..)
  file(GLOB sh_sources ${root}/render/sh/src/*.cpp)
  set(sources ${root}/probes/lattice/src/probe_field.cpp ${root}/probes/runtime/src/probe_volume.cpp ${sh_sources})
  set(includes ${root}/render/core/include ${root}/render/sh/include ${root}/probes/lattice/include
               ${root}/probes/runtime/include ${root}/tests/support)
  set(warnings -Wall -Wextra -Werror)
  set(fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)

  add_executable(fuzz_probe_file fuzz_probe_file.cpp ${sources})
  target_include_directories(fuzz_probe_file PRIVATE ${includes})
  target_compile_options(fuzz_probe_file PRIVATE ${warnings} ${fuzz_flags} -fno-math-errno)
  # The batch kernel's baseline copy alone: the same code as its AVX2 and AVX-512 copies, which
  # under the sanitizers take minutes more to compile (probe_volume.cpp, Note [Kernel copies]).
  target_compile_definitions(fuzz_probe_file PRIVATE NIMBUS_KERNEL_COPIES=0)
  target_link_options(fuzz_probe_file PRIVATE ${fuzz_flags})
  target_link_libraries(fuzz_probe_file PRIVATE glm::glm)

  add_executable(make_seeds make_seeds.cpp ${root}/probes/lattice/src/probe_field.cpp)
  target_include_directories(make_seeds PRIVATE ${includes})
  target_compile_options(make_seeds PRIVATE ${warnings})
  target_link_libraries(make_seeds PRIVATE glm::glm)
  return()
endif()

add_executable(make_seeds make_seeds.cpp)
target_link_libraries(make_seeds PRIVATE nimbus::lattice)
target_include_directories(make_seeds PRIVATE ${NIMBUS_TEST_SUPPORT_DIR})
nimbus_target_warnings(make_seeds)

add_executable(fuzz_replay fuzz_probe_file.cpp replay_main.cpp)
target_link_libraries(fuzz_replay PRIVATE nimbus::runtime)
nimbus_target_warnings(fuzz_replay)

add_test(NAME fuzz.seeds COMMAND make_seeds ${CMAKE_CURRENT_BINARY_DIR}/seeds)
set_tests_properties(fuzz.seeds PROPERTIES FIXTURES_SETUP fuzz_seeds)
add_test(NAME fuzz.replay COMMAND fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/regressions ${CMAKE_CURRENT_BINARY_DIR}/seeds)
set_tests_properties(fuzz.replay PROPERTIES FIXTURES_REQUIRED fuzz_seeds TIMEOUT 300)

# The scene JSON, fields (.naof/.nsof), image, cloud-medium and PRT (.nprt) targets need the full
# libraries. In this build each is replayed over its generated seeds and its regressions
# (ctest fuzz.<target>.replay; under ASan/UBSan in the sanitizer build). With
# NIMBUS_LIBFUZZER (clang, tools/fuzz.sh) they are libFuzzer executables instead.
if(TARGET nimbus::fields AND TARGET nimbus::cloud AND TARGET nimbus::image AND TARGET nimbus::prt)
  set(nimbus_fuzz_libs_scene nimbus::scene nimbus::image nimbus::vdb OpenVDB::openvdb)
  set(nimbus_fuzz_libs_fields nimbus::fields)
  set(nimbus_fuzz_libs_image nimbus::image nimbus::sh)
  set(nimbus_fuzz_libs_medium nimbus::cloud OpenVDB::openvdb)
  set(nimbus_fuzz_libs_prt nimbus::prt_runtime)
  option(NIMBUS_LIBFUZZER "Build the fuzz targets as libFuzzer executables (clang)" OFF)
  add_executable(make_fuzz_seeds make_fuzz_seeds.cpp)
  target_link_libraries(make_fuzz_seeds PRIVATE nimbus::fields nimbus::image nimbus::prt)
  nimbus_target_warnings(make_fuzz_seeds)
  if(NOT NIMBUS_LIBFUZZER)
    add_test(NAME fuzz.more_seeds COMMAND make_fuzz_seeds ${CMAKE_CURRENT_BINARY_DIR}/more_seeds)
    set_tests_properties(fuzz.more_seeds PROPERTIES FIXTURES_SETUP fuzz_more_seeds)
  endif()
  foreach(t IN ITEMS scene fields image medium prt)
    if(NIMBUS_LIBFUZZER)
      add_executable(fuzz_${t} fuzz_${t}.cpp)
      target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
      target_link_libraries(fuzz_${t} PRIVATE ${nimbus_fuzz_libs_${t}})
    else()
      add_executable(fuzz_replay_${t} fuzz_${t}.cpp replay_main.cpp)
      target_link_libraries(fuzz_replay_${t} PRIVATE ${nimbus_fuzz_libs_${t}})
      nimbus_target_warnings(fuzz_replay_${t})
      add_test(NAME fuzz.${t}.replay
               COMMAND fuzz_replay_${t} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t} ${CMAKE_CURRENT_BINARY_DIR}/more_seeds/${t})
      set_tests_properties(fuzz.${t}.replay PROPERTIES FIXTURES_REQUIRED fuzz_more_seeds TIMEOUT 300)
    endif()
  endforeach()
endif()
