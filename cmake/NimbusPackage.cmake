# Installs the CMake package so that an outside project can
#   find_package(nimbus [COMPONENTS sh image …])
# and link nimbus::sh etc. Each module has its own export set; the config file loads the
# requested components (all installed ones by default) and finds their dependencies.
include(CMakePackageConfigHelpers)
get_property(NIMBUS_INSTALLED_MODULES GLOBAL PROPERTY NIMBUS_MODULES)
get_property(NIMBUS_CONFIG_GRAPH GLOBAL PROPERTY NIMBUS_CONFIG_GRAPH)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/nimbusConfig.cmake.in
  ${PROJECT_BINARY_DIR}/nimbusConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nimbus)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/nimbusConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/nimbusConfig.cmake
              ${PROJECT_BINARY_DIR}/nimbusConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nimbus)
