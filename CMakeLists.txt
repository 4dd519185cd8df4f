# nimbus — volumetric lighting and irradiance volumes.
#
# Layout: one CMake target per module folder, public headers under
# <module>/include/nimbus/<module>/, private sources under <module>/src/, each exported as
# nimbus::<module>. Dependencies point one way: tools → probes, volume → render.
cmake_minimum_required(VERSION 3.25)
# C is enabled because VTK's MPI module needs MPI::MPI_C (docs/build.md).
project(nimbus VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(NIMBUS_BUILD_TESTS "Build the unit tests" ON)
option(NIMBUS_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(NIMBUS_BUILD_TOOLS "Build the nimbus command-line tool" ON)
option(NIMBUS_SHARED_LIBS "Build the nimbus modules as shared libraries" OFF)
set(NIMBUS_SANITIZE "" CACHE STRING "Sanitizers for project code, e.g. address,undefined")

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(NimbusOptions)
include(NimbusDependencies)
include(GNUInstallDirs)

add_subdirectory(render)
add_subdirectory(probes)
add_subdirectory(volume)
add_subdirectory(tools)
if(NIMBUS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NIMBUS_BUILD_BENCH)
  add_subdirectory(bench)
endif()

include(NimbusPackage)
