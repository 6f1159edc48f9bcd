# runners/: the domain libraries that run things (control, sysid, studies),
# then the executables' code (process loops, bench, the CLI `pneuma`).
set(pneuma_data_definitions PNEUMA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PNEUMA_INSTALL_DATADIR="${CMAKE_INSTALL_FULL_DATADIR}/pneuma")
add_subdirectory(control)
add_subdirectory(sysid)
add_subdirectory(adapt)
add_subdirectory(studies)
add_subdirectory(loops)
add_subdirectory(bench)
add_subdirectory(cli)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/reports/ DESTINATION ${CMAKE_INSTALL_DATADIR}/pneuma/reports
  FILES_MATCHING PATTERN "*.py")
