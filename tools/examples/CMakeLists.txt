# A five-minute read for engine programmers: load a bake, move an object, sample it.
add_executable(runtime_example runtime_example.cpp)
target_link_libraries(runtime_example PRIVATE nimbus::runtime)
nimbus_target_warnings(runtime_example)
