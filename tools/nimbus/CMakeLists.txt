# build/bin/nimbus — the command-line tool. One file per command group; main.cpp alone maps
# errors to exit codes.
find_package(X11 REQUIRED) # viz asks X for its display before VTK (which aborts without one)
add_executable(nimbus
  bake_command.cpp
  cloud_command.cpp
  display.cpp
  fields_command.cpp
  fog_render.cpp
  main.cpp
  mpi_session.cpp
  prt_command.cpp
  sample_command.cpp
  scene_command.cpp
  sh_command.cpp
  view_command.cpp
  viz_command.cpp)
target_link_libraries(nimbus PRIVATE nimbus::sh nimbus::image nimbus::scene nimbus::cubemap nimbus::reference nimbus::bake nimbus::lattice nimbus::lattice_writer nimbus::runtime nimbus::export nimbus::cloud nimbus::fields nimbus::prt nimbus::viz glfw OpenGL::GL X11::X11 TBB::tbb CLI11::CLI11 nlohmann_json::nlohmann_json MPI::MPI_C)
target_compile_definitions(nimbus PRIVATE NIMBUS_VERSION="${PROJECT_VERSION}")
nimbus_target_warnings(nimbus)
install(TARGETS nimbus RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
