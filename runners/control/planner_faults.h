#pragma once
// Test-only planner fault injection for `pneuma mpc --inject-planner-faults`:
// a schedule of windows in which the planner throws or returns NaN, played
// against the controller's own hook (MpcController::InjectPlannerFault, the
// one the closed-loop tests use). Soak tests use it; nobody else should.
#include <atomic>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "pneuma/runners/control/mpc_controller.h"

namespace pneuma {

struct PlannerFaultWindow {
  MpcController::Fault kind = MpcController::Fault::kThrow;
  double start_s = 0;   ///< seconds after the schedule starts
  double length_s = 0;  ///< [s], > 0
  // Filled while playing: when the window really began and ended (steady clock).
  uint64_t began_ns = 0, ended_ns = 0;
};

/// Parses "KIND@START+LENGTH[,KIND@START+LENGTH...]", KIND throw | nan, times
/// in seconds (START >= 0, LENGTH > 0), windows in order and not overlapping.
/// Throws std::invalid_argument naming the flag, the item and what was expected.
std::vector<PlannerFaultWindow> ParsePlannerFaults(std::string_view spec,
                                                   std::string_view flag = "--inject-planner-faults");

/// Plays the windows on the calling thread against mpc, from now: sets each
/// fault at its start, clears it at its end, records the times; returns
/// early (fault cleared) when stop is set.
void PlayPlannerFaults(MpcController& mpc, std::vector<PlannerFaultWindow>& windows,
                       const std::atomic<bool>& stop);

/// [{kind, start_s, length_s, began_mono_ns, ended_mono_ns}, ...]
nlohmann::json PlannerFaultsJson(const std::vector<PlannerFaultWindow>& windows);

}  // namespace pneuma
