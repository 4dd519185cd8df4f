nimbus_add_gtest(test_cubemap SOURCES capture_test.cpp area_light_test.cpp LIBS nimbus::cubemap nimbus::scene nimbus::sh TBB::tbb)
