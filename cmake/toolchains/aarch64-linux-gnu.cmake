# Cross-compiling nimbus's runtime for aarch64 Linux with Debian's cross compiler
# (g++-aarch64-linux-gnu), its tests run under qemu-user (docs/build.md, "Other machines"):
#   cmake -S . -B build-aarch64 -DNIMBUS_RUNTIME_ONLY=ON \
#         -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/aarch64-linux-gnu.cmake && ctest --test-dir build-aarch64
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
# ctest runs every test executable through qemu with the cross sysroot's loader and libraries.
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64 -L /usr/aarch64-linux-gnu)
# GLM is header-only and the same on every target, but its package points at the host's
# /usr/include, which must not reach a cross compiler: its headers alone, from a folder of
# their own (cmake/NimbusDependencies.cmake reads NIMBUS_GLM_INCLUDE_DIR).
set(_nimbus_glm ${CMAKE_BINARY_DIR}/glm-headers)
if(NOT EXISTS ${_nimbus_glm}/glm)
  file(MAKE_DIRECTORY ${_nimbus_glm})
  file(CREATE_LINK /usr/include/glm ${_nimbus_glm}/glm SYMBOLIC)
endif()
set(NIMBUS_GLM_INCLUDE_DIR ${_nimbus_glm} CACHE PATH "GLM's headers (a folder holding glm/), for a cross build")
