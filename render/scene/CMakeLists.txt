# nimbus::scene — the scene model and its JSON format, mesh import (Assimp), and ray casting
# (Embree 3).
# OpenVDB fog volumes (scene media of type "vdb") read through nimbus::vdb where it is built.
set(_nimbus_scene_private embree assimp::assimp nlohmann_json::nlohmann_json)
if(NIMBUS_WITH_OPENVDB)
  list(APPEND _nimbus_scene_private nimbus::vdb)
endif()
nimbus_add_module(scene
  SOURCES
    src/medium.cpp
    src/mesh_import.cpp
    src/ray_tracer.cpp
    src/scene.cpp
    src/scene_loader.cpp
  PUBLIC_DEPS nimbus::core nimbus::sh nimbus::image glm::glm
  PRIVATE_DEPS ${_nimbus_scene_private})
if(NIMBUS_WITH_OPENVDB)
  target_compile_definitions(nimbus_scene PRIVATE NIMBUS_SCENE_WITH_VDB=1)
endif()
