# Volumetric lighting beside the probes (see volume/README.md).
if(NIMBUS_HAVE_CLOUD)
  add_subdirectory(cloud)
endif()
if(NIMBUS_HAVE_SCENE)
  add_subdirectory(fields)
  add_subdirectory(prt)
endif()
