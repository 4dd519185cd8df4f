# nimbus::bake — the probe bake as named stages (include/nimbus/bake/bake.h lists them).
nimbus_add_module(bake
  SOURCES
    src/bake.cpp
    src/capture_pass.cpp
    src/checkpoint.cpp
    src/dilate.cpp
    src/distribution.cpp
    src/error_estimate.cpp
    src/gradients.cpp
    src/lattice_plan.cpp
    src/refine.cpp
    src/light_layers.cpp
    src/relocate.cpp
    src/representation.cpp
    src/sample.cpp
  PUBLIC_DEPS nimbus::lattice nimbus::scene nimbus::sh nimbus::cubemap
  PRIVATE_DEPS nimbus::reference TBB::tbb nlohmann_json::nlohmann_json)
