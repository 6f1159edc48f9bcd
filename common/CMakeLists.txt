# pneuma_common: the utilities every role shares (output files, latency
# statistics, tracking error, real-time priority, strict YAML fields). Depends
# on no other Pneuma library.
pneuma_library(pneuma_common EXPORT_NAME common
  SOURCES output_guard.cc output_file.cc input_file.cc file_lock.cc child_process.cc realtime_priority.cc
  PRIVATE_HEADERS yaml_fields.h)
target_link_libraries(pneuma_common PRIVATE fmt::fmt)
