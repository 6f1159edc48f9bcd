# The `pneuma rig` process: the simulated rig served over UDP.
pneuma_app_library(pneuma_rig_app SOURCES rig_process.cc)
target_link_libraries(pneuma_rig_app PUBLIC pneuma_sim pneuma_protocol PRIVATE fmt::fmt Threads::Threads)
