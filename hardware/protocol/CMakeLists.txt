# pneuma_protocol: the driver <-> controller wire protocol (pure encode /
# decode and the session state machines), the UDP transport, the watchdog and
# the driver interface. Links nothing numerical: no models, no SUNDIALS
# (tests/hardware/protocol_deps_test.sh proves it).
pneuma_library(pneuma_protocol EXPORT_NAME protocol
  SOURCES wire_protocol.cc protocol_session.cc watchdog.cc udp.cc udp_driver.cc)
# zlib only for crc32(); no zlib type appears in a public header.
target_link_libraries(pneuma_protocol PUBLIC pneuma_common PRIVATE ZLIB::ZLIB fmt::fmt Threads::Threads)
