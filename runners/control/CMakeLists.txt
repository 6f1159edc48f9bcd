# pneuma_control: the real-time controller (MPC planner thread, policy triple
# buffer, PIDF baseline, state map), the plants it runs against (the simulated
# rig in process, the planning model) and the simulated closed loop.
pneuma_library(pneuma_control EXPORT_NAME control
  SOURCES mpc_controller.cc pidf_controller.cc state_map.cc planner_faults.cc streamed_reference.cc
          rig_plant.cc model_plant.cc closed_loop.cc deploy_config.cc)
target_link_libraries(pneuma_control PUBLIC pneuma_solvers pneuma_sim pneuma_protocol nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt yaml-cpp Threads::Threads)
