# One smoke test per third-party dependency: it links, and it does real work. Each links only
# the library it checks.
function(nimbus_add_smoke name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(smoke_${name} ${name}_smoke.cpp)
  target_link_libraries(smoke_${name} PRIVATE ${ARG_LIBS} GTest::gtest_main)
  target_include_directories(smoke_${name} PRIVATE ${NIMBUS_TEST_SUPPORT_DIR})
  target_compile_definitions(smoke_${name} PRIVATE NIMBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  nimbus_target_warnings(smoke_${name})
endfunction()

nimbus_add_smoke(openvdb LIBS OpenVDB::openvdb)
nimbus_add_smoke(openimageio LIBS OpenImageIO::OpenImageIO)
nimbus_add_smoke(vtk LIBS ${NIMBUS_VTK_IO_LIBS})
vtk_module_autoinit(TARGETS smoke_vtk MODULES ${NIMBUS_VTK_IO_LIBS})
nimbus_add_smoke(embree LIBS embree)
nimbus_add_smoke(assimp LIBS assimp::assimp)
nimbus_add_smoke(glfw LIBS glfw OpenGL::GL)
nimbus_add_smoke(tbb LIBS TBB::tbb)

foreach(dep openvdb openimageio vtk embree assimp tbb)
  gtest_discover_tests(smoke_${dep} TEST_PREFIX "deps." DISCOVERY_TIMEOUT 60)
endforeach()

# GLFW needs a display: run it under Xvfb (Mesa llvmpipe) when xvfb-run exists. The leak
# checker is off for it: Mesa's and X11's one-time allocations are not ours to free.
# -noreset as for test_viz (tests/viz/CMakeLists.txt).
find_program(XVFB_RUN xvfb-run)
if(XVFB_RUN)
  add_test(NAME deps.GlfwSmoke.OpensAWindowUnderXvfb
           COMMAND ${XVFB_RUN} -a -s "-screen 0 640x480x24 -noreset" $<TARGET_FILE:smoke_glfw>)
  set_tests_properties(deps.GlfwSmoke.OpensAWindowUnderXvfb PROPERTIES
                       ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0;LIBGL_ALWAYS_SOFTWARE=1" TIMEOUT 120)
else()
  add_test(NAME deps.GlfwSmoke.OpensAWindowUnderXvfb COMMAND ${CMAKE_COMMAND} -E echo "xvfb-run not found")
  set_tests_properties(deps.GlfwSmoke.OpensAWindowUnderXvfb PROPERTIES DISABLED TRUE)
endif()
