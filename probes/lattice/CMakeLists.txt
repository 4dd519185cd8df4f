# nimbus::lattice — the probe lattice (bricks, per-probe data) and the .nprobe file format.
# GLM and the standard library only, so the runtime library can share it.
nimbus_add_module(lattice
  SOURCES src/probe_field.cpp
  PUBLIC_DEPS nimbus::core glm::glm)
