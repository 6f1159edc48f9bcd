# pneuma_runners: studies, result files and the command-line runners; `pneuma` the CLI.
add_library(pneuma_runners result_io.cc result_reader.cc study.cc compare.cc progress.cc machine_info.cc
  report_runner.cc)
add_library(pneuma::runners ALIAS pneuma_runners)
set_target_properties(pneuma_runners PROPERTIES EXPORT_NAME runners)
target_link_libraries(pneuma_runners PUBLIC pneuma_solvers nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt yaml-cpp Threads::Threads)
target_compile_definitions(pneuma_runners PRIVATE PNEUMA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PNEUMA_INSTALL_DATADIR="${CMAKE_INSTALL_FULL_DATADIR}/pneuma")
pneuma_warnings(pneuma_runners)

add_executable(pneuma cli/main.cc cli/list_commands.cc cli/solve_command.cc cli/compare_command.cc
  cli/merge_report_commands.cc)
target_link_libraries(pneuma PRIVATE pneuma_runners CLI11::CLI11 fmt::fmt)
set_target_properties(pneuma PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
pneuma_warnings(pneuma)

install(TARGETS pneuma_runners EXPORT pneumaTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS pneuma RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ./ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pneuma/runners FILES_MATCHING PATTERN "*.h")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/reports/ DESTINATION ${CMAKE_INSTALL_DATADIR}/pneuma/reports
  FILES_MATCHING PATTERN "*.py")
