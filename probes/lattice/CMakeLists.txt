# nimbus::lattice — the probe lattice (bricks, per-probe data) and reading the .nprobe file
# format. GLM and the standard library only, so the runtime library can share it.
nimbus_add_module(lattice
  SOURCES src/probe_field.cpp
  PUBLIC_DEPS nimbus::core glm::glm)
# nimbus::lattice_writer — writing .nprobe files, atomically (POSIX: nimbus/core/atomic_file.h);
# not part of the runtime's closure, and not built with it alone.
if(NOT NIMBUS_RUNTIME_ONLY)
  nimbus_add_module(lattice_writer
    SOURCES src/probe_file_writer.cpp
    PUBLIC_DEPS nimbus::lattice)
endif()
