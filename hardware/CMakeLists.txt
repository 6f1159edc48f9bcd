# pneuma_hardware: the driver <-> controller wire protocol (pure encode /
# decode and the session state machines), the UDP transport, and the
# simulated rig (plant, driver interface, the `pneuma rig` process). The
# protocol half depends on no other Pneuma library; the simulated rig uses
# pneuma_models' physics. Only the sim code includes SUNDIALS (privately).
add_library(pneuma_hardware
  wire_protocol.cc protocol_session.cc watchdog.cc udp.cc udp_driver.cc
  rig_config.cc sim_rig.cc in_process_driver.cc rig_log.cc rig_process.cc fault_relay.cc)
add_library(pneuma::hardware ALIAS pneuma_hardware)
set_target_properties(pneuma_hardware PROPERTIES EXPORT_NAME hardware)
target_include_directories(pneuma_hardware PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/pneuma>)
# zlib only for crc32(); no zlib, SUNDIALS or yaml-cpp type appears in a public header.
target_link_libraries(pneuma_hardware PUBLIC pneuma_models
  PRIVATE ZLIB::ZLIB fmt::fmt yaml-cpp Threads::Threads
          SUNDIALS::cvodes_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunmatrixsparse_shared SUNDIALS::sunlinsolklu_shared)
pneuma_warnings(pneuma_hardware)
install(TARGETS pneuma_hardware EXPORT pneumaTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ./ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pneuma/hardware FILES_MATCHING PATTERN "*.h")
