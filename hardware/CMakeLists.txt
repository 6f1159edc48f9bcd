# pneuma_hardware: the driver <-> controller wire protocol (pure encode /
# decode and the session state machines) and the UDP transport. Depends on
# no other Pneuma library.
add_library(pneuma_hardware
  wire_protocol.cc protocol_session.cc watchdog.cc udp.cc)
add_library(pneuma::hardware ALIAS pneuma_hardware)
set_target_properties(pneuma_hardware PROPERTIES EXPORT_NAME hardware)
target_include_directories(pneuma_hardware PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/pneuma>)
# zlib only for crc32(); no zlib type appears in a public header.
target_link_libraries(pneuma_hardware PRIVATE ZLIB::ZLIB)
pneuma_warnings(pneuma_hardware)
install(TARGETS pneuma_hardware EXPORT pneumaTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ./ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pneuma/hardware FILES_MATCHING PATTERN "*.h")
