# nimbus::image — reading and writing RGB float images (HDR, EXR incl. DWAB, PFM, PNG) through
# OpenImageIO, with atomic writes.
nimbus_add_module(image
  SOURCES src/image.cpp
  PUBLIC_DEPS nimbus::core
  PRIVATE_DEPS OpenImageIO::OpenImageIO)
