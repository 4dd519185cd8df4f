# nimbus::core — what every module shares (header-only, the standard library and GLM): the
# exception hierarchy, named limits and constants, atomic file output, the binary encoding
# and checksum of nimbus files, the random-number generator, frames and direction samplers.
nimbus_add_module(core HEADER_ONLY PUBLIC_DEPS glm::glm)
