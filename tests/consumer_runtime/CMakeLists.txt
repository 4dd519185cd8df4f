# An engine-side consumer: find_package(nimbus COMPONENTS runtime) and nothing heavy. The
# check below fails the configure if the runtime's link interface pulls in Embree, OpenVDB,
# VTK, OpenImageIO, TBB, Assimp or GLFW.
cmake_minimum_required(VERSION 3.25)
project(nimbus_runtime_consumer LANGUAGES C CXX)
find_package(nimbus 0.1 REQUIRED COMPONENTS runtime)
foreach(heavy embree OpenVDB::openvdb VTK::CommonCore TBB::tbb OpenImageIO::OpenImageIO assimp::assimp glfw)
  if(TARGET ${heavy})
    message(FATAL_ERROR "find_package(nimbus COMPONENTS runtime) brought in ${heavy}")
  endif()
endforeach()
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE nimbus::runtime)
# The C API from C99 (linked as C++: the library is).
add_executable(consumer_c main_c.c)
set_target_properties(consumer_c PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF LINKER_LANGUAGE CXX)
target_link_libraries(consumer_c PRIVATE nimbus::runtime)
