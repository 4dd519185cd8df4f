# nimbus::runtime — the sampling library engines link: GLM and the standard library only
# (through nimbus::lattice, which is GLM and std too).
nimbus_add_module(runtime
  SOURCES src/probe_volume.cpp
  PUBLIC_DEPS nimbus::lattice nimbus::core glm::glm)
