# pneuma_solvers: the solver interface, its registry and every backend.
file(GLOB ipopt_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ipopt/*.cc)
add_library(pneuma_solvers
  result.cc gains.cc solver.cc block_pool.cc registry.cc policy.cc
  ddp/augmented_lagrangian.cc ddp/ddp_core.cc ddp/ddp_solver.cc
  alddp/alddp.cc
  ${ipopt_sources})
add_library(pneuma::solvers ALIAS pneuma_solvers)
set_target_properties(pneuma_solvers PROPERTIES EXPORT_NAME solvers)
target_link_libraries(pneuma_solvers PUBLIC pneuma_problems Threads::Threads PRIVATE fmt::fmt PkgConfig::IPOPT)
pneuma_warnings(pneuma_solvers)
install(TARGETS pneuma_solvers EXPORT pneumaTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ./ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pneuma/solvers FILES_MATCHING PATTERN "*.h")
