add_subdirectory(nimbus)
