# nimbus::scene — the scene model and its JSON format, mesh import (Assimp), and ray casting
# (Embree 3).
nimbus_add_module(scene
  SOURCES
    src/medium.cpp
    src/mesh_import.cpp
    src/ray_tracer.cpp
    src/scene.cpp
    src/scene_loader.cpp
  PUBLIC_DEPS nimbus::core nimbus::sh nimbus::image glm::glm
  PRIVATE_DEPS embree assimp::assimp nlohmann_json::nlohmann_json)
