# `pneuma`, the command line: one file per subcommand (or pair); main.cc lists them.
file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(pneuma ${cli_sources})
target_link_libraries(pneuma PRIVATE pneuma_bench_suite pneuma_adapt pneuma_loops pneuma_rig_app pneuma_relay
  pneuma_studies pneuma_sysid CLI11::CLI11 fmt::fmt)
set_target_properties(pneuma PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
pneuma_warnings(pneuma)
install(TARGETS pneuma RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# `pneuma --version`: the project version and the git revision at configure time.
execute_process(COMMAND git -C ${PROJECT_SOURCE_DIR} rev-parse --short HEAD OUTPUT_VARIABLE pneuma_git_revision
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT pneuma_git_revision)
  set(pneuma_git_revision unknown)
endif()
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/main.cc PROPERTIES COMPILE_DEFINITIONS
  "PNEUMA_VERSION=\"${PROJECT_VERSION}\";PNEUMA_GIT_REVISION=\"${pneuma_git_revision}\"")
