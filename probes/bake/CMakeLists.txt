# nimbus::bake — the probe bake: capture passes, progressive radiosity, validity, gradients.
nimbus_add_module(bake
  SOURCES src/bake.cpp src/sample.cpp
  PUBLIC_DEPS nimbus::lattice nimbus::scene nimbus::sh
  PRIVATE_DEPS nimbus::cubemap nimbus::reference TBB::tbb nlohmann_json::nlohmann_json)
