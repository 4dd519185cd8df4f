nimbus_add_gtest(test_render
  SOURCES capture_test.cpp reference_test.cpp
  LIBS nimbus::scene nimbus::cubemap nimbus::reference nimbus::sh TBB::tbb)
