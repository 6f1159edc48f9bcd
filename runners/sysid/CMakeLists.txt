# pneuma_sysid: model identification from logs (excitation plans, log CSV,
# fits of the thin-plate and parametric models, validation, params output).
file(GLOB sysid_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
pneuma_library(pneuma_sysid EXPORT_NAME sysid SOURCES ${sysid_sources})
target_link_libraries(pneuma_sysid PUBLIC pneuma_solvers pneuma_models PRIVATE fmt::fmt PkgConfig::IPOPT)
target_compile_definitions(pneuma_sysid PRIVATE ${pneuma_data_definitions})
