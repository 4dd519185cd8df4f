nimbus_add_gtest(test_cli SOURCES cli_test.cpp cli_property_test.cpp mpi_test.cpp checkpoint_test.cpp
  LIBS nimbus::image nimbus::lattice nimbus::cloud nimbus::fields nimbus::prt_runtime nlohmann_json::nlohmann_json)
target_compile_definitions(test_cli PRIVATE NIMBUS_BIN="$<TARGET_FILE:nimbus>" NIMBUS_MPIEXEC="${MPIEXEC_EXECUTABLE}")
add_dependencies(test_cli nimbus)
