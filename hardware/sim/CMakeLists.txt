# pneuma_sim: the simulated rig (rig config, the coupled plant, the in-process
# driver, the rig log) on pneuma_models' physics. Only this code and
# models/cvodes_* include SUNDIALS (privately).
pneuma_library(pneuma_sim EXPORT_NAME sim
  SOURCES rig_config.cc sim_rig.cc in_process_driver.cc rig_log.cc)
target_link_libraries(pneuma_sim PUBLIC pneuma_protocol pneuma_models
  PRIVATE pneuma_yaml fmt::fmt yaml-cpp Threads::Threads
          SUNDIALS::cvodes_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunmatrixsparse_shared SUNDIALS::sunlinsolklu_shared)
