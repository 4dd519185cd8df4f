add_subdirectory(core)
add_subdirectory(sh)
add_subdirectory(image)
