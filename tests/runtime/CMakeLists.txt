nimbus_add_gtest(test_runtime SOURCES runtime_test.cpp light_layers_test.cpp sky_layer_test.cpp fog_test.cpp
  LIBS nimbus::runtime nimbus::lattice_writer nimbus::bake nimbus::reference nimbus::scene TBB::tbb)
nimbus_add_gtest(test_runtime_kernel SOURCES kernel_test.cpp LIBS nimbus::runtime)
