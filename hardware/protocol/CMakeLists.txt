# pneuma_protocol: the driver <-> controller wire protocol (pure encode /
# decode and the session state machines), the UDP transport, the watchdog and
# the driver interface. Links nothing numerical: no models, no SUNDIALS
# (tests/hardware/protocol_deps_test.sh proves it).
pneuma_library(pneuma_protocol EXPORT_NAME protocol
  SOURCES wire_protocol.cc key_file.cc protocol_session.cc reference_channel.cc watchdog.cc udp.cc udp_driver.cc)
# zlib only for crc32(), libsodium only for the link's HMAC-SHA-256 tags; no
# zlib or libsodium type appears in a public header.
target_link_libraries(pneuma_protocol PUBLIC pneuma_common PRIVATE ZLIB::ZLIB PkgConfig::SODIUM fmt::fmt Threads::Threads)
