# nimbus::prt_runtime — an object's transfer vectors, their .nprt file, shading them under a
# lighting, lit by the probe runtime: GLM, the SH core, the probe runtime and the standard
# library only, what an engine links.
nimbus_add_module(prt_runtime
  SOURCES src/transfer_field.cpp src/probe_lighting.cpp src/lobes.cpp src/neighbourhood.cpp
  PUBLIC_DEPS nimbus::runtime nimbus::sh nimbus::core glm::glm)
if(NOT NIMBUS_HAVE_SCENE)
  return()
endif()
# nimbus::prt — precomputed radiance transfer for rigid dynamic objects (Sloan 2002):
# per-vertex transfer vectors, unshadowed, shadowed and interreflected, ray-cast with Embree.
nimbus_add_module(prt
  SOURCES src/transfer.cpp src/transfer_file_writer.cpp src/lobe_fit.cpp src/neighbourhood_bake.cpp
  PUBLIC_DEPS nimbus::prt_runtime nimbus::scene nimbus::sh nimbus::core glm::glm
  PRIVATE_DEPS TBB::tbb)
