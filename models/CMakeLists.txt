# pneuma_models: the pneumatic physics. No dependency on problems or solvers.
add_library(pneuma_models
  thin_plate.cc chamber.cc parametric.cc joint.cc cvodes_chamber.cc)
add_library(pneuma::models ALIAS pneuma_models)
set_target_properties(pneuma_models PROPERTIES EXPORT_NAME models)
target_include_directories(pneuma_models PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/pneuma>)
# Only the CVODES integrators include SUNDIALS headers.
target_link_libraries(pneuma_models PUBLIC Eigen3::Eigen
  PRIVATE fmt::fmt SUNDIALS::cvodes_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunmatrixdense_shared SUNDIALS::sunlinsoldense_shared
          SUNDIALS::sunmatrixsparse_shared SUNDIALS::sunlinsolklu_shared)
pneuma_warnings(pneuma_models)
install(TARGETS pneuma_models EXPORT pneumaTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ./ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pneuma/models FILES_MATCHING PATTERN "*.h")
