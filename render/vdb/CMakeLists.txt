# nimbus::vdb — OpenVDB files written through nimbus's checked atomic writer.
nimbus_add_module(vdb
  SOURCES src/vdb_file.cpp src/dense_grid.cpp
  PUBLIC_DEPS nimbus::core OpenVDB::openvdb)
