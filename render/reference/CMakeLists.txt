# nimbus::reference — the unbiased Monte Carlo path tracer every fast path is measured against.
nimbus_add_module(reference
  SOURCES src/path_tracer.cpp
  PUBLIC_DEPS nimbus::scene nimbus::sh
  PRIVATE_DEPS nimbus::cubemap TBB::tbb)
