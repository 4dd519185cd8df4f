nimbus_add_gtest(test_runtime SOURCES runtime_test.cpp
  LIBS nimbus::runtime nimbus::bake nimbus::scene TBB::tbb)
