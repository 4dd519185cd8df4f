add_subdirectory(nimbus)
add_subdirectory(examples)
