nimbus_add_gtest(test_sh
  SOURCES
    basis_test.cpp
    convolution_test.cpp
    cubemap_test.cpp
    exponential_test.cpp
    peer_test.cpp
    product_test.cpp
    projection_test.cpp
    rotation_test.cpp
    windowing_test.cpp
  LIBS nimbus::sh nimbus::image nlohmann_json::nlohmann_json)
