# The probe lattice and its file format, the bake (issue 4), and later the runtime library.
add_subdirectory(lattice)
add_subdirectory(bake)
add_subdirectory(export)
add_subdirectory(runtime)
