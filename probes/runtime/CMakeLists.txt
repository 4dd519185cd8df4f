# nimbus::runtime — the sampling library engines link: GLM and the standard library only
# (through nimbus::lattice and nimbus::sh, which are GLM and std too).
nimbus_add_module(runtime
  SOURCES src/probe_volume.cpp src/c_api.cpp src/froxels.cpp
  PUBLIC_DEPS nimbus::lattice nimbus::sh nimbus::core glm::glm)
# Lets the batch kernel's square roots vectorise (errno is never read); results unchanged.
target_compile_options(nimbus_runtime PRIVATE -fno-math-errno)
