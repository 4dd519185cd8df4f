nimbus_add_gtest(test_core SOURCES core_test.cpp half_test.cpp LIBS nimbus::core)
