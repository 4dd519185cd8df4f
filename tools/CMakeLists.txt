# The nimbus command line (every module), and the engine-side example (the runtime alone).
if(NIMBUS_BUILD_TOOLS)
  add_subdirectory(nimbus)
endif()
add_subdirectory(examples)
