# An outside project consuming an installed nimbus: find_package(nimbus COMPONENTS sh) and
# link nimbus::sh, nothing else.
cmake_minimum_required(VERSION 3.25)
project(nimbus_consumer LANGUAGES CXX)
find_package(nimbus 0.1 REQUIRED COMPONENTS sh)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE nimbus::sh)
