nimbus_add_gtest(test_lattice SOURCES probe_file_test.cpp runtime_light_test.cpp LIBS nimbus::lattice nimbus::lattice_writer)
