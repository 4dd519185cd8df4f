# Warning and sanitizer settings for project code only (third-party headers come in as
# SYSTEM includes through their imported targets, so they do not trip -Werror).

# -ffast-math is never used: bakes must be reproducible and IEEE-correct (docs/conventions.md).
set(NIMBUS_WARNING_FLAGS
    -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Woverloaded-virtual
    -Wold-style-cast -Wcast-align -Wdouble-promotion -Wformat=2
    -Wimplicit-fallthrough -Werror)

if(NIMBUS_SANITIZE)
  string(REPLACE "," ";" _nimbus_san_list "${NIMBUS_SANITIZE}")
  foreach(_san IN LISTS _nimbus_san_list)
    if(NOT _san MATCHES "^(address|undefined|leak|thread)$")
      message(FATAL_ERROR "NIMBUS_SANITIZE: unknown sanitizer '${_san}' "
                          "(expected a comma-separated list of address, undefined, leak, thread)")
    endif()
  endforeach()
  set(NIMBUS_SANITIZE_FLAGS -fsanitize=${NIMBUS_SANITIZE} -fno-omit-frame-pointer
      -fno-sanitize-recover=all)
  # Debug information comes from the build type (tools/test.sh asks for -O1 -g1: line tables
  # are all a sanitizer report needs, and they compile in half the time of -O2 -g).
  add_compile_options(${NIMBUS_SANITIZE_FLAGS})
  add_link_options(${NIMBUS_SANITIZE_FLAGS})
endif()

# nimbus_target_warnings(<target>): project warnings as errors on one target.
function(nimbus_target_warnings target)
  target_compile_options(${target} PRIVATE ${NIMBUS_WARNING_FLAGS})
endfunction()

# nimbus_add_module(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...] [HEADER_ONLY])
# Defines target nimbus_<name> with alias nimbus::<name>, public headers in include/, and
# registers it for installation under the export set nimbus-<name>-targets, with the
# dependencies nimbusConfig.cmake loads for it. Call in dependency order (the config includes
# the modules' target files in the order they were added).
function(nimbus_add_module name)
  cmake_parse_arguments(ARG "HEADER_ONLY" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target nimbus_${name})
  if(ARG_HEADER_ONLY)
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_link_libraries(${target} INTERFACE ${ARG_PUBLIC_DEPS})
    target_compile_features(${target} INTERFACE cxx_std_20)
  else()
    if(NIMBUS_SHARED_LIBS)
      add_library(${target} SHARED ${ARG_SOURCES})
    else()
      add_library(${target} STATIC ${ARG_SOURCES})
    endif()
    target_include_directories(${target} PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
      PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
    target_compile_features(${target} PUBLIC cxx_std_20)
    nimbus_target_warnings(${target})
  endif()
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name})
  add_library(nimbus::${name} ALIAS ${target})
  install(TARGETS ${target} EXPORT nimbus-${name}-targets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT nimbus-${name}-targets NAMESPACE nimbus::
          FILE nimbus-${name}-targets.cmake
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/nimbus)
  set_property(GLOBAL APPEND PROPERTY NIMBUS_MODULES ${name})

  # What an installed consumer of this module must load first: the nimbus modules it links
  # and the packages of its imported targets (private ones too: a static library's link
  # interface names them). nimbusConfig.cmake is generated from these lines.
  set(_modules "")
  set(_packages "")
  set(_vtk "")
  foreach(_dep IN LISTS ARG_PUBLIC_DEPS ARG_PRIVATE_DEPS)
    if(_dep MATCHES "^nimbus::(.+)$")
      list(APPEND _modules ${CMAKE_MATCH_1})
    elseif(_dep MATCHES "^VTK::(.+)$")
      list(APPEND _vtk ${CMAKE_MATCH_1})
    elseif(DEFINED NIMBUS_PACKAGE_${_dep})
      list(APPEND _packages "${NIMBUS_PACKAGE_${_dep}}")
    else()
      message(FATAL_ERROR "nimbus_add_module(${name}): no package is known for '${_dep}': add NIMBUS_PACKAGE_${_dep} "
                          "to cmake/NimbusDependencies.cmake")
    endif()
  endforeach()
  list(REMOVE_DUPLICATES _packages)
  set_property(GLOBAL APPEND_STRING PROPERTY NIMBUS_CONFIG_GRAPH
    "set(_nimbus_deps_${name} \"${_modules}\")\nset(_nimbus_packages_${name} \"${_packages}\")\nset(_nimbus_vtk_${name} \"${_vtk}\")\n")
endfunction()
