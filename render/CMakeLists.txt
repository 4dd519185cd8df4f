# The base layer every other part builds on (docs/architecture.md). core and sh need GLM
# alone; the rest need the dependencies named in cmake/NimbusDependencies.cmake.
add_subdirectory(core)
add_subdirectory(sh)
if(NIMBUS_HAVE_IMAGE)
  add_subdirectory(image)
endif()
if(NIMBUS_HAVE_SCENE)
  add_subdirectory(scene)
  add_subdirectory(cubemap)
  add_subdirectory(reference)
endif()
