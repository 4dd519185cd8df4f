nimbus_add_gtest(test_reference SOURCES reference_test.cpp LIBS nimbus::reference nimbus::cubemap nimbus::scene nimbus::sh TBB::tbb)
