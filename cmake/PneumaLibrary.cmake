# One library per role. Every project header is included as
# "pneuma/<folder>/<file>.h": the build tree gets include/pneuma -> the source
# root, the install tree include/pneuma/<folder>/, so a consumer's own
# problems/ or solvers/ folders cannot clash with ours.
set(PNEUMA_INCLUDE_ROOT ${PROJECT_BINARY_DIR}/include)
file(MAKE_DIRECTORY ${PNEUMA_INCLUDE_ROOT})
if(NOT EXISTS ${PNEUMA_INCLUDE_ROOT}/pneuma)
  file(CREATE_LINK ${PROJECT_SOURCE_DIR} ${PNEUMA_INCLUDE_ROOT}/pneuma SYMBOLIC)
endif()

# Warnings apply to our targets only, never to dependencies.
function(pneuma_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
endfunction()

# pneuma_library(<target> EXPORT_NAME <name> SOURCES ... [PRIVATE_HEADERS ...])
# An installed library of this folder: exported as pneuma::<name>, its headers
# (all *.h below the folder except PRIVATE_HEADERS) installed as
# include/pneuma/<folder>/...
function(pneuma_library target)
  cmake_parse_arguments(A "" "EXPORT_NAME" "SOURCES;PRIVATE_HEADERS" ${ARGN})
  add_library(${target} ${A_SOURCES})
  add_library(pneuma::${A_EXPORT_NAME} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${A_EXPORT_NAME})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PNEUMA_INCLUDE_ROOT}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  pneuma_warnings(${target})
  install(TARGETS ${target} EXPORT pneumaTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  file(RELATIVE_PATH folder ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
  file(GLOB_RECURSE headers RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
  foreach(h IN LISTS headers)
    if(NOT h IN_LIST A_PRIVATE_HEADERS)
      get_filename_component(sub ${h} DIRECTORY)
      install(FILES ${h} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pneuma/${folder}/${sub})
    endif()
  endforeach()
endfunction()

# pneuma_app_library(<target> SOURCES ...): the code of an executable (the CLI,
# the process loops, the bench, test tools). Static, never installed.
function(pneuma_app_library target)
  cmake_parse_arguments(A "" "" "SOURCES" ${ARGN})
  add_library(${target} STATIC ${A_SOURCES})
  target_include_directories(${target} PUBLIC ${PNEUMA_INCLUDE_ROOT})
  pneuma_warnings(${target})
endfunction()
