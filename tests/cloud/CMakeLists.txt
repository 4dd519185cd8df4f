nimbus_add_gtest(test_cloud SOURCES cloud_test.cpp
  LIBS nimbus::cloud nimbus::sh OpenVDB::openvdb TBB::tbb)
