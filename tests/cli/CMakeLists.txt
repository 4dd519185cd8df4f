nimbus_add_gtest(test_cli SOURCES cli_test.cpp LIBS nimbus::image nlohmann_json::nlohmann_json)
target_compile_definitions(test_cli PRIVATE NIMBUS_BIN="$<TARGET_FILE:nimbus>")
add_dependencies(test_cli nimbus)
