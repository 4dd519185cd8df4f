# An engine-side consumer: find_package(nimbus COMPONENTS runtime) and nothing heavy. The
# check below fails the configure if the runtime's link interface pulls in Embree, OpenVDB,
# VTK, OpenImageIO, TBB, Assimp or GLFW.
cmake_minimum_required(VERSION 3.25)
project(nimbus_runtime_consumer LANGUAGES CXX)
find_package(nimbus 0.1 REQUIRED COMPONENTS runtime)
foreach(heavy embree OpenVDB::openvdb VTK::CommonCore TBB::tbb OpenImageIO::OpenImageIO assimp::assimp glfw)
  if(TARGET ${heavy})
    message(FATAL_ERROR "find_package(nimbus COMPONENTS runtime) brought in ${heavy}")
  endif()
endforeach()
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE nimbus::runtime)
