# nimbus::cloud — diffuse cloud-volume PRT on OpenVDB grids.
nimbus_add_module(cloud
  SOURCES src/medium.cpp src/transfer.cpp src/render.cpp src/reference.cpp
  PUBLIC_DEPS nimbus::sh nimbus::core glm::glm
  PRIVATE_DEPS nimbus::vdb OpenVDB::openvdb TBB::tbb)
