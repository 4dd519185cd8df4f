nimbus_add_gtest(test_scene SOURCES scene_test.cpp LIBS nimbus::scene nimbus::image)
