# pneuma_solvers: the solver interface, its registry and every backend. Only
# solvers/ipopt/ includes Ipopt headers (ipopt_headers.h is not installed).
file(GLOB ipopt_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ipopt/*.cc)
pneuma_library(pneuma_solvers EXPORT_NAME solvers
  SOURCES result.cc gains.cc solver.cc block_pool.cc registry.cc policy.cc
          ddp/augmented_lagrangian.cc ddp/ddp_core.cc ddp/ddp_solver.cc
          alddp/alddp.cc
          ${ipopt_sources}
  PRIVATE_HEADERS ipopt/ipopt_headers.h ipopt/run_tnlp.h ipopt/tnlp_adapter.h ipopt/triplet_sink.h)
target_link_libraries(pneuma_solvers PUBLIC pneuma_problems Threads::Threads PRIVATE fmt::fmt PkgConfig::IPOPT)
