nimbus_add_gtest(test_export SOURCES export_test.cpp
  LIBS nimbus::export nimbus::bake nimbus::lattice nimbus::scene OpenVDB::openvdb ${NIMBUS_VTK_IO_LIBS})
