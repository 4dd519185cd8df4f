# nimbus::viz — offscreen VTK renderings of probe fields for `nimbus viz` (docs/viz.md). A
# tool library: built and linked by the nimbus tool and its tests, not installed.
add_library(nimbus_viz STATIC src/probe_viz.cpp)
add_library(nimbus::viz ALIAS nimbus_viz)
target_include_directories(nimbus_viz PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(nimbus_viz PUBLIC nimbus::lattice nimbus::scene PRIVATE nimbus::runtime nimbus::sh nimbus::image ${NIMBUS_VTK_VIZ_LIBS} ${NIMBUS_VTK_IO_LIBS})
target_compile_features(nimbus_viz PUBLIC cxx_std_20)
nimbus_target_warnings(nimbus_viz)
# VTK's object factories (the OpenGL2 render window, FreeType text) register through autoinit.
vtk_module_autoinit(TARGETS nimbus_viz MODULES ${NIMBUS_VTK_VIZ_LIBS})
