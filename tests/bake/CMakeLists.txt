nimbus_add_gtest(test_bake
  SOURCES bake_test.cpp dering_test.cpp levels_test.cpp stages_test.cpp
  LIBS nimbus::bake nimbus::runtime nimbus::lattice nimbus::reference nimbus::cubemap nimbus::scene TBB::tbb
  # The Levels tests share one bake of two rooms with two levels (levels_test.cpp).
  ONE_PROCESS Levels)
