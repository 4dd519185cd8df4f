# Volumetric lighting beside the probes (see volume/README.md).
if(NIMBUS_HAVE_CLOUD)
  add_subdirectory(cloud)
endif()
if(NIMBUS_HAVE_SCENE)
  add_subdirectory(fields)
endif()
# PRT objects: the precompute needs the scene (Embree); prt_runtime, what engines link, is
# built in every configuration, the runtime-only one included.
add_subdirectory(prt)
