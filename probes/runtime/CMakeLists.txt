# nimbus::runtime — the sampling library engines link: GLM and the standard library only
# (through nimbus::lattice and nimbus::sh, which are GLM and std too).
nimbus_add_module(runtime
  SOURCES src/probe_volume.cpp
  PUBLIC_DEPS nimbus::lattice nimbus::sh nimbus::core glm::glm)
