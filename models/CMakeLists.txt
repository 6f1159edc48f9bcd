# pneuma_models: the pneumatic physics. No dependency on problems or solvers.
pneuma_library(pneuma_models EXPORT_NAME models
  SOURCES thin_plate.cc chamber.cc parametric.cc joint.cc cvodes_chamber.cc)
# Only the CVODES integrators include SUNDIALS headers.
target_link_libraries(pneuma_models PUBLIC pneuma_common Eigen3::Eigen
  PRIVATE fmt::fmt SUNDIALS::cvodes_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunmatrixdense_shared SUNDIALS::sunlinsoldense_shared
          SUNDIALS::sunmatrixsparse_shared SUNDIALS::sunlinsolklu_shared)
