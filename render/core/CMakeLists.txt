# nimbus::core — the exception hierarchy and atomic file output shared by every module
# (header-only, standard library only).
nimbus_add_module(core HEADER_ONLY)
