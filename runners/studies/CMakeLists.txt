# pneuma_studies: studies and their result files (study files, compare,
# sweep, the entry runner, result I/O, progress, machine info, the report).
file(GLOB studies_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
pneuma_library(pneuma_studies EXPORT_NAME studies SOURCES ${studies_sources})
target_link_libraries(pneuma_studies PUBLIC pneuma_control pneuma_solvers nlohmann_json::nlohmann_json
  PRIVATE pneuma_yaml fmt::fmt yaml-cpp Threads::Threads)
target_compile_definitions(pneuma_studies PRIVATE ${pneuma_data_definitions})
