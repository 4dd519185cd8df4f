# The probe lattice and its file format, the runtime library engines link (GLM alone), the
# bake, the exports and the visualization of probe fields.
add_subdirectory(lattice)
add_subdirectory(runtime)
if(NIMBUS_HAVE_SCENE)
  add_subdirectory(bake)
endif()
if(NIMBUS_HAVE_EXPORT)
  add_subdirectory(export)
endif()
if(NIMBUS_HAVE_VIZ)
  add_subdirectory(viz)
endif()
