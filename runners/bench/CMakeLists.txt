# The figures of `pneuma bench` (not an installed library).
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
pneuma_app_library(pneuma_bench_suite SOURCES ${bench_sources})
target_link_libraries(pneuma_bench_suite PUBLIC pneuma_loops pneuma_rig_app pneuma_studies
  PRIVATE fmt::fmt Threads::Threads)
