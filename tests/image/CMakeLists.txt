nimbus_add_gtest(test_image SOURCES image_test.cpp LIBS nimbus::image OpenImageIO::OpenImageIO)
