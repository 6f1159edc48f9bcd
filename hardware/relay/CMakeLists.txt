# The fault-injecting relay of `pneuma relay` (a test and soak tool).
pneuma_app_library(pneuma_relay SOURCES fault_relay.cc)
target_link_libraries(pneuma_relay PUBLIC pneuma_protocol PRIVATE pneuma_common fmt::fmt Threads::Threads)
