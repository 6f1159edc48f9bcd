# pneuma_runners: studies, result files and the command-line runners; `pneuma` the CLI.
# Subfolders own their files (globbed): sysid/ identification, mpc/ the real-time controller,
# bench/ the performance figures of `pneuma bench`.
file(GLOB runner_subfolder_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sysid/*.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/mpc/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cc)
add_library(pneuma_runners output_guard.cc result_io.cc result_reader.cc study.cc compare.cc entry_runner.cc sweep.cc progress.cc machine_info.cc
  report_runner.cc ${runner_subfolder_sources})
add_library(pneuma::runners ALIAS pneuma_runners)
set_target_properties(pneuma_runners PROPERTIES EXPORT_NAME runners)
target_link_libraries(pneuma_runners PUBLIC pneuma_solvers pneuma_hardware nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt yaml-cpp Threads::Threads PkgConfig::IPOPT)
target_compile_definitions(pneuma_runners PRIVATE PNEUMA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PNEUMA_INSTALL_DATADIR="${CMAKE_INSTALL_FULL_DATADIR}/pneuma")
pneuma_warnings(pneuma_runners)

# One file per subcommand (or pair of related ones); main.cc lists them.
file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
add_executable(pneuma ${cli_sources})
target_link_libraries(pneuma PRIVATE pneuma_runners pneuma_hardware CLI11::CLI11 fmt::fmt)
set_target_properties(pneuma PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
pneuma_warnings(pneuma)

install(TARGETS pneuma_runners EXPORT pneumaTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS pneuma RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ./ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pneuma/runners FILES_MATCHING PATTERN "*.h")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/reports/ DESTINATION ${CMAKE_INSTALL_DATADIR}/pneuma/reports
  FILES_MATCHING PATTERN "*.py")
