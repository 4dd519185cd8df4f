nimbus_add_gtest(test_prt SOURCES transfer_test.cpp transfer_file_test.cpp probe_lighting_test.cpp lobes_test.cpp prt_runtime_test.cpp neighbourhood_test.cpp
  LIBS nimbus::prt nimbus::fields nimbus::scene nimbus::sh TBB::tbb)
