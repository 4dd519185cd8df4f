# Tests: one GoogleTest executable per module (tests/<module>/, named like it), dependency
# smoke tests, CLI tests and outside consumers of the installed package. All run under ctest.
# A module's tests are built when the module is (cmake/NimbusDependencies.cmake); the
# runtime-only build (NIMBUS_RUNTIME_ONLY) runs the probe-file fuzz corpus, the runtime
# consumer, the kernel test and the PRT runtime's test, with GoogleTest built from its sources
# (below).
set(NIMBUS_TEST_SUPPORT_DIR ${CMAKE_CURRENT_SOURCE_DIR}/support)

if(NOT NIMBUS_RUNTIME_ONLY)
  include(GoogleTest)

  # nimbus_add_gtest(<name> SOURCES ... LIBS ... [ONE_PROCESS <suite>...])
  # Every test is its own ctest entry, except the suites named ONE_PROCESS: each runs as one
  # entry (<suite>.all), so that what its tests share (a static bake) is made once per run.
  function(nimbus_add_gtest name)
    cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;ONE_PROCESS" ${ARGN})
    add_executable(${name} ${ARG_SOURCES})
    target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main)
    target_include_directories(${name} PRIVATE ${NIMBUS_TEST_SUPPORT_DIR})
    target_compile_definitions(${name} PRIVATE NIMBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    nimbus_target_warnings(${name})
    set(filter "")
    foreach(suite IN LISTS ARG_ONE_PROCESS)
      add_test(NAME ${suite}.all COMMAND ${name} --gtest_filter=${suite}.*)
      set_tests_properties(${suite}.all PROPERTIES TIMEOUT 900)
      list(APPEND filter "${suite}.*")
    endforeach()
    if(filter)
      list(JOIN filter ":" filter)
      gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${filter}" PROPERTIES TIMEOUT 900)
    else()
      gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
    endif()
  endfunction()

  add_subdirectory(core)
  add_subdirectory(lattice)
  if(NIMBUS_HAVE_IMAGE AND TARGET nlohmann_json::nlohmann_json)
    add_subdirectory(sh)
  endif()
  if(NIMBUS_HAVE_IMAGE)
    add_subdirectory(image)
  endif()
  if(NIMBUS_HAVE_SCENE)
    foreach(module IN ITEMS scene cubemap reference bake runtime fields prt)
      add_subdirectory(${module})
    endforeach()
  endif()
  if(NIMBUS_HAVE_SCENE AND NIMBUS_HAVE_EXPORT)
    add_subdirectory(export)
  endif()
  if(NIMBUS_HAVE_CLOUD)
    add_subdirectory(cloud)
  endif()
  if(NIMBUS_HAVE_VIZ)
    add_subdirectory(viz)
  endif()
  if(NIMBUS_HAVE_ALL)
    add_subdirectory(deps)
  endif()
  if(NIMBUS_BUILD_TOOLS)
    add_subdirectory(cli)
  endif()
endif()
add_subdirectory(fuzz)

# The runtime's C API from a C99 consumer (nimbus_runtime.h), on the fuzz corpus's first seed.
add_executable(test_runtime_c runtime_c/c_api_test.c)
set_target_properties(test_runtime_c PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF LINKER_LANGUAGE CXX)
target_compile_options(test_runtime_c PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_link_libraries(test_runtime_c PRIVATE nimbus::runtime m)
add_test(NAME runtime.c_api COMMAND test_runtime_c ${CMAKE_CURRENT_BINARY_DIR}/fuzz/seeds/seed0.nprobe)
set_tests_properties(runtime.c_api PROPERTIES FIXTURES_REQUIRED fuzz_seeds)

# The runtime alone (and cross-compiled: cmake/toolchains/): its kernel test, with GoogleTest
# built from source by the same compiler (Debian's googletest package, /usr/src/googletest).
if(NIMBUS_RUNTIME_ONLY)
  set(NIMBUS_GTEST_SOURCE_DIR /usr/src/googletest CACHE PATH "GoogleTest's sources, for the runtime-only build's kernel test")
  if(EXISTS ${NIMBUS_GTEST_SOURCE_DIR}/CMakeLists.txt)
    set(BUILD_GMOCK OFF CACHE BOOL "" FORCE)
    set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
    add_subdirectory(${NIMBUS_GTEST_SOURCE_DIR} googletest EXCLUDE_FROM_ALL SYSTEM)
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU") # GCC 12's -Wrestrict false positive in gtest.cc's string code
      target_compile_options(gtest PRIVATE -Wno-restrict)
    endif()
    # One GoogleTest executable, one ctest entry: <target> from <source>, linking <lib>.
    function(nimbus_add_runtime_only_test target source lib test)
      add_executable(${target} ${source})
      target_link_libraries(${target} PRIVATE ${lib} gtest_main)
      target_include_directories(${target} PRIVATE ${NIMBUS_TEST_SUPPORT_DIR})
      nimbus_target_warnings(${target})
      add_test(NAME ${test} COMMAND ${target})
      set_tests_properties(${test} PROPERTIES TIMEOUT 600)
    endfunction()
    nimbus_add_runtime_only_test(test_runtime_kernel runtime/kernel_test.cpp nimbus::runtime runtime.kernel)
    # PRT objects' runtime (nimbus::prt_runtime) as engines build it.
    nimbus_add_runtime_only_test(test_prt_runtime prt/prt_runtime_test.cpp nimbus::prt_runtime prt.runtime)
    # The batch kernel against the scalar path (bench/runtime_ratio.cpp): not a test, a figure.
    add_executable(runtime_ratio ${PROJECT_SOURCE_DIR}/bench/runtime_ratio.cpp)
    target_link_libraries(runtime_ratio PRIVATE nimbus::runtime)
    target_include_directories(runtime_ratio PRIVATE ${NIMBUS_TEST_SUPPORT_DIR})
    nimbus_target_warnings(runtime_ratio)
  else()
    message(STATUS "nimbus: no GoogleTest sources at ${NIMBUS_GTEST_SOURCE_DIR}: the runtime's kernel test is not built")
  endif()
endif()

# Outside CMake projects that find_package(nimbus) the installed tree: one links nimbus::sh,
# one nimbus::runtime (and fails if that brings in a heavy package). Not under sanitizers:
# each installs and builds a separate project.
if(NOT NIMBUS_SANITIZE AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME consumer.find_package
           COMMAND ${CMAKE_COMMAND}
             -DNIMBUS_BUILD_DIR=${PROJECT_BINARY_DIR}
             -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
             -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer-work
             -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
  set_tests_properties(consumer.find_package PROPERTIES TIMEOUT 600)
  add_test(NAME consumer.find_package_runtime
           COMMAND ${CMAKE_COMMAND}
             -DNIMBUS_BUILD_DIR=${PROJECT_BINARY_DIR}
             -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer_runtime
             -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer-runtime-work
             -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
  set_tests_properties(consumer.find_package_runtime PROPERTIES TIMEOUT 600)
endif()
