nimbus_add_gtest(test_scene SOURCES scene_test.cpp LIBS nimbus::scene nimbus::image)
if(NIMBUS_WITH_OPENVDB)
  nimbus_add_gtest(test_scene_vdb SOURCES vdb_media_test.cpp LIBS nimbus::scene nimbus::vdb)
endif()

# The JSON Schema against the bundled scenes (when python3 has jsonschema).
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_FOUND)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import jsonschema" RESULT_VARIABLE _nimbus_no_jsonschema
                  OUTPUT_QUIET ERROR_QUIET)
  if(NOT _nimbus_no_jsonschema)
    add_test(NAME scene.SchemaMatchesBundledScenes
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/validate_schema.py ${PROJECT_SOURCE_DIR})
  endif()
endif()
