# VTK renderings need an X display: the test runs under Xvfb (Mesa llvmpipe) when xvfb-run
# exists, and skips otherwise. The leak checker is off for it: Mesa's and X11's one-time
# allocations are not ours to free. -noreset: by default the X server resets when its last
# client disconnects, and a client that connects during the reset (the next test's window, a
# moment after the last one closed) is dropped: "bad X server connection", seen once on a
# loaded 2-core machine.
add_executable(test_viz viz_test.cpp)
target_link_libraries(test_viz PRIVATE nimbus::viz nimbus::lattice nimbus::sh VTK::IOImage VTK::CommonDataModel GTest::gtest_main)
target_include_directories(test_viz PRIVATE ${NIMBUS_TEST_SUPPORT_DIR})
target_compile_definitions(test_viz PRIVATE NIMBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
nimbus_target_warnings(test_viz)
vtk_module_autoinit(TARGETS test_viz MODULES VTK::IOImage)
find_program(XVFB_RUN xvfb-run)
if(XVFB_RUN)
  add_test(NAME viz.RenderingsUnderXvfb COMMAND ${XVFB_RUN} -a -s "-screen 0 640x480x24 -noreset" $<TARGET_FILE:test_viz>)
else()
  add_test(NAME viz.RenderingsUnderXvfb COMMAND $<TARGET_FILE:test_viz>)
endif()
set_tests_properties(viz.RenderingsUnderXvfb PROPERTIES ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0;LIBGL_ALWAYS_SOFTWARE=1" TIMEOUT 300)

