# pneuma_problems: the optimal-control problem interface, costs, references,
# the shipped problems and the YAML problem files.
add_library(pneuma_problems
  ocp.cc stacked.cc reference.cc exogenous.cc tracking_cost.cc chamber_dynamics.cc
  path_constraints.cc problem_config.cc build_problem.cc registry.cc problem_file.cc)
add_library(pneuma::problems ALIAS pneuma_problems)
set_target_properties(pneuma_problems PROPERTIES EXPORT_NAME problems)
target_link_libraries(pneuma_problems PUBLIC pneuma_models PRIVATE fmt::fmt yaml-cpp)
pneuma_warnings(pneuma_problems)
install(TARGETS pneuma_problems EXPORT pneumaTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ./ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pneuma/problems FILES_MATCHING PATTERN "*.h")
