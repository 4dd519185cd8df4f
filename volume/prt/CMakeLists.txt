# nimbus::prt — precomputed radiance transfer for rigid dynamic objects (Sloan 2002):
# per-vertex transfer vectors, unshadowed, shadowed and interreflected.
nimbus_add_module(prt
  SOURCES src/transfer.cpp
  PUBLIC_DEPS nimbus::scene nimbus::sh nimbus::core glm::glm
  PRIVATE_DEPS TBB::tbb)
