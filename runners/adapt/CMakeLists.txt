# pneuma_adapt: online model adaptation (docs/adaptation.md): the background
# refit thread behind `pneuma mpc --adapt` and its log.
pneuma_library(pneuma_adapt EXPORT_NAME adapt SOURCES adaptation.cc adapt_log.cc adapt_session.cc)
target_link_libraries(pneuma_adapt PUBLIC pneuma_sysid pneuma_control nlohmann_json::nlohmann_json PRIVATE fmt::fmt Threads::Threads)
