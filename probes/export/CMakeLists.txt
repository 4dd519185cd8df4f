# nimbus::export — probe fields as OpenVDB grids and VTK poly data.
nimbus_add_module(export
  SOURCES src/export.cpp
  PUBLIC_DEPS nimbus::lattice
  PRIVATE_DEPS nimbus::vdb nimbus::sh OpenVDB::openvdb ${NIMBUS_VTK_IO_LIBS})
