# pneuma_problems: the optimal-control problem interface, costs, references,
# the shipped problems and the YAML problem files.
pneuma_library(pneuma_problems EXPORT_NAME problems
  SOURCES ocp.cc stacked.cc reference.cc exogenous.cc tracking_cost.cc chamber_dynamics.cc
          path_constraints.cc problem_config.cc build_problem.cc registry.cc problem_file.cc)
target_link_libraries(pneuma_problems PUBLIC pneuma_models PRIVATE pneuma_yaml fmt::fmt yaml-cpp)
