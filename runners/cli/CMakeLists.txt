# `pneuma`, the command line: one file per subcommand (or pair); main.cc lists them.
file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(pneuma ${cli_sources})
target_link_libraries(pneuma PRIVATE pneuma_bench_suite pneuma_loops pneuma_rig_app pneuma_relay
  pneuma_studies pneuma_sysid CLI11::CLI11 fmt::fmt)
set_target_properties(pneuma PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
pneuma_warnings(pneuma)
install(TARGETS pneuma RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
