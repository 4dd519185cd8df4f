# nimbus::sh — the spherical-harmonics core: basis, projection, rotation, convolution,
# windowing, triple products. GLM and the standard library only.
nimbus_add_module(sh
  SOURCES
    src/basis.cpp
    src/convolution.cpp
    src/cubemap.cpp
    src/exponential.cpp
    src/image_view.cpp
    src/product.cpp
    src/projection.cpp
    src/rotation.cpp
    src/windowing.cpp
  PUBLIC_DEPS nimbus::core glm::glm)
