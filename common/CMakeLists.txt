# pneuma_common: the utilities every role shares (output files, latency
# statistics, tracking error, real-time priority). Depends on no other Pneuma
# library and on no YAML: pneuma_protocol links it.
file(GLOB common_headers RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
pneuma_library(pneuma_common EXPORT_NAME common
  SOURCES output_guard.cc output_file.cc staged_folder.cc input_file.cc file_lock.cc child_process.cc realtime_priority.cc signals.cc
  PRIVATE_HEADERS yaml_reader.h cli_numbers.h)
target_link_libraries(pneuma_common PRIVATE fmt::fmt)

# pneuma_yaml: the one strict YAML reader (yaml_reader.h) of problem, rig,
# study and sweep files. Its header names yaml-cpp types, so it is not
# installed (every header here is installed by pneuma_common, or private).
pneuma_library(pneuma_yaml EXPORT_NAME yaml
  SOURCES yaml_reader.cc
  PRIVATE_HEADERS ${common_headers})
target_link_libraries(pneuma_yaml PRIVATE fmt::fmt yaml-cpp)
