# nimbus::cubemap — ray-cast cube-map capture at a point and its SH (through the SH core's
# projection tables), with delta lights added in closed form.
nimbus_add_module(cubemap
  SOURCES src/capture.cpp src/lights.cpp
  PUBLIC_DEPS nimbus::scene nimbus::sh)
