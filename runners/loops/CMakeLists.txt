# The process loops behind `pneuma mpc` (UDP controller), `pneuma excite` and
# `pneuma experiment`: executables' code, not an installed library.
pneuma_app_library(pneuma_loops SOURCES udp_loop.cc tick_log.cc reference_endpoint.cc stream_metrics.cc commander.cc excite.cc experiments.cc adapt_experiment.cc)
target_link_libraries(pneuma_loops PUBLIC pneuma_adapt pneuma_studies pneuma_sysid pneuma_control pneuma_protocol
  PRIVATE fmt::fmt Threads::Threads)
