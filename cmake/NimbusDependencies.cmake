# Finds nimbus's dependencies from Debian 12's packages, in the order that works
# (docs/build.md explains each pitfall). Finding is central; *linking* is per module: each
# module links only what it uses, and the SH core, the lattice and the runtime need nothing
# but GLM.
#
# Every heavy dependency is optional: NIMBUS_WITH_<DEP> (ON by default) finds it, and the
# modules, tools and tests that need a dependency that is off are left out.
# NIMBUS_RUNTIME_ONLY=ON turns every one off and builds nimbus::runtime (with core, sh and
# lattice) from GLM and a compiler alone — what an engine vendors.

option(NIMBUS_RUNTIME_ONLY "Build only nimbus::runtime and what it needs (GLM and a compiler)" OFF)
set(NIMBUS_OPTIONAL_DEPENDENCIES EMBREE OPENIMAGEIO OPENVDB VTK GLFW TBB)
option(NIMBUS_WITH_EMBREE "Embree (with Assimp and nlohmann-json): scenes, capture, the bake, fields" ON)
option(NIMBUS_WITH_OPENIMAGEIO "OpenImageIO: images and environment maps" ON)
option(NIMBUS_WITH_OPENVDB "OpenVDB: cloud PRT and the VDB export" ON)
option(NIMBUS_WITH_VTK "VTK (with MPI): the VTK export and nimbus viz" ON)
option(NIMBUS_WITH_GLFW "GLFW and OpenGL: the viewer" ON)
option(NIMBUS_WITH_TBB "TBB: every parallel module" ON)
if(NIMBUS_RUNTIME_ONLY)
  foreach(_dep IN LISTS NIMBUS_OPTIONAL_DEPENDENCIES)
    set(NIMBUS_WITH_${_dep} OFF)
  endforeach()
  set(NIMBUS_BUILD_TOOLS OFF)
  set(NIMBUS_BUILD_BENCH OFF)
endif()

if(NIMBUS_GLM_INCLUDE_DIR)                         # a cross build (cmake/toolchains/): GLM's headers alone
  add_library(glm::glm INTERFACE IMPORTED)
  set_target_properties(glm::glm PROPERTIES INTERFACE_INCLUDE_DIRECTORIES ${NIMBUS_GLM_INCLUDE_DIR})
else()
  find_package(glm CONFIG REQUIRED)               # libglm-dev 0.9.9.8 → glm::glm
endif()
find_package(Threads REQUIRED)

if(NIMBUS_WITH_TBB)
  # TBB in config mode before OpenVDB: otherwise OpenVDB's find module defines TBB::tbb
  # alone and TBB's own config fails afterwards.
  find_package(TBB CONFIG REQUIRED)               # libtbb-dev → TBB::tbb
endif()
if(NIMBUS_WITH_OPENVDB)
  # OpenVDB ships a find module, not a config; it asks Boost for iostreams. Installed
  # consumers find the module in the same folder (nimbusConfig.cmake).
  find_path(NIMBUS_OPENVDB_MODULE_DIR FindOpenVDB.cmake
            PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB /usr/local/lib/cmake/OpenVDB /usr/lib/cmake/OpenVDB
            NO_DEFAULT_PATH)
  if(NOT NIMBUS_OPENVDB_MODULE_DIR)
    message(FATAL_ERROR "NIMBUS_WITH_OPENVDB: FindOpenVDB.cmake not found (install libopenvdb-dev, or set NIMBUS_OPENVDB_MODULE_DIR)")
  endif()
  list(APPEND CMAKE_MODULE_PATH ${NIMBUS_OPENVDB_MODULE_DIR})
  find_package(OpenVDB REQUIRED)                  # libopenvdb-dev 10.0.1 → OpenVDB::openvdb
endif()
if(NIMBUS_WITH_EMBREE)
  find_package(embree 3 REQUIRED)                 # libembree-dev 3.13.5 → embree
  find_package(assimp CONFIG REQUIRED)            # libassimp-dev 5.2 → assimp::assimp
  find_package(nlohmann_json 3 CONFIG REQUIRED)   # nlohmann-json3-dev
endif()
if(NIMBUS_WITH_GLFW)
  find_package(glfw3 3.3 REQUIRED)                # libglfw3-dev 3.3.8 → glfw
  find_package(OpenGL REQUIRED COMPONENTS OpenGL) # OpenGL::GL (the viewer)
endif()
if(NIMBUS_WITH_OPENIMAGEIO)
  # OpenImageIO's exported targets reference /usr/bin/iconvert and /usr/include/opencv4:
  # openimageio-tools and libopencv-core-dev must be installed.
  find_package(OpenImageIO CONFIG REQUIRED)       # libopenimageio-dev 2.4.7
endif()
if(NIMBUS_WITH_VTK)
  # VTK's VTK::mpi needs MPI::MPI_C, so MPI comes first (C is enabled in project()).
  find_package(MPI REQUIRED COMPONENTS C)
  # The file formats (nimbus::export) and, for `nimbus viz` (probes/viz), offscreen rendering.
  set(NIMBUS_VTK_IO_LIBS VTK::CommonCore VTK::CommonDataModel VTK::IOXML VTK::IOLegacy)
  set(NIMBUS_VTK_VIZ_LIBS VTK::RenderingCore VTK::RenderingOpenGL2 VTK::RenderingFreeType VTK::RenderingAnnotation
      VTK::FiltersSources VTK::FiltersCore VTK::IOImage VTK::InteractionStyle)
  find_package(VTK 9 REQUIRED COMPONENTS CommonCore CommonDataModel IOXML IOLegacy
               RenderingCore RenderingOpenGL2 RenderingFreeType RenderingAnnotation FiltersSources FiltersCore IOImage
               InteractionStyle)
endif()

# What each part of the tree can be built with.
macro(nimbus_have var) # nimbus_have(<var> <condition>…): <var> is ON when the condition holds
  if(${ARGN})
    set(${var} ON)
  else()
    set(${var} OFF)
  endif()
endmacro()
nimbus_have(NIMBUS_HAVE_IMAGE NIMBUS_WITH_OPENIMAGEIO)
nimbus_have(NIMBUS_HAVE_SCENE NIMBUS_WITH_EMBREE AND NIMBUS_HAVE_IMAGE AND NIMBUS_WITH_TBB) # scene … bake, fields
nimbus_have(NIMBUS_HAVE_EXPORT NIMBUS_WITH_OPENVDB AND NIMBUS_WITH_VTK)
nimbus_have(NIMBUS_HAVE_CLOUD NIMBUS_WITH_OPENVDB AND NIMBUS_WITH_TBB)
nimbus_have(NIMBUS_HAVE_VIZ NIMBUS_WITH_VTK AND NIMBUS_HAVE_SCENE)
nimbus_have(NIMBUS_HAVE_ALL NIMBUS_HAVE_SCENE AND NIMBUS_HAVE_EXPORT AND NIMBUS_HAVE_CLOUD AND NIMBUS_HAVE_VIZ AND NIMBUS_WITH_GLFW)
foreach(_part BUILD_TOOLS BUILD_BENCH)
  if(NIMBUS_${_part} AND NOT NIMBUS_HAVE_ALL)
    message(STATUS "nimbus: NIMBUS_${_part} needs every NIMBUS_WITH_* dependency; leaving it out")
    set(NIMBUS_${_part} OFF)
  endif()
endforeach()
# nlohmann-json is header-only: the SH tests read the peer's vectors with it whenever it is there.
if(NOT NIMBUS_WITH_EMBREE AND NOT NIMBUS_RUNTIME_ONLY)
  find_package(nlohmann_json 3 CONFIG QUIET)
endif()
if(NIMBUS_BUILD_TOOLS)
  find_package(CLI11 CONFIG REQUIRED)             # libcli11-dev → CLI11::CLI11
endif()
if(NIMBUS_BUILD_TESTS AND NOT NIMBUS_RUNTIME_ONLY)
  find_package(GTest CONFIG REQUIRED)             # libgtest-dev → GTest::gtest_main
endif()
if(NIMBUS_BUILD_BENCH)
  find_package(benchmark CONFIG REQUIRED)         # libbenchmark-dev → benchmark::benchmark
endif()

# The package an installed module must find for each imported target it links:
# nimbus_add_module writes these into nimbusConfig.cmake (VTK components are collected
# separately). A module that links a target missing here fails the configure.
set(NIMBUS_PACKAGE_glm::glm "glm CONFIG")
set(NIMBUS_PACKAGE_TBB::tbb "TBB CONFIG")
set(NIMBUS_PACKAGE_embree "embree 3")
set(NIMBUS_PACKAGE_assimp::assimp "assimp CONFIG")
set(NIMBUS_PACKAGE_nlohmann_json::nlohmann_json "nlohmann_json 3 CONFIG")
set(NIMBUS_PACKAGE_OpenImageIO::OpenImageIO "OpenImageIO CONFIG")
set(NIMBUS_PACKAGE_OpenVDB::openvdb "OpenVDB")
