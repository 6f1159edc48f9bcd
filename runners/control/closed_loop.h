#pragma once
// Receding-horizon runs in simulated time: controller against a plant, tick
// by tick, with the planner's real compute time measured and (optionally)
// injected as policy delay.
#include <string>
#include <vector>

#include "pneuma/runners/control/controller.h"
#include "pneuma/runners/control/plant.h"

namespace pneuma {

/// How long after a sample its policy may be used.
struct LatencyModel {
  enum Kind { kZero, kMeasured, kFixed } kind = kMeasured;
  double fixed_ms = 0;
  /// "measured" | "0" | a number of milliseconds.
  static LatencyModel Parse(const std::string& text);
};

struct ClosedLoopOptions {
  double duration_s = 2.0;
  double settle_s = 0.25;      ///< metrics skip the first settle_s
  LatencyModel latency;
};

struct ClosedLoopMetrics {
  double rmse_kPa = 0, max_error_kPa = 0;     ///< over all actuators, after settle_s (pressure tracking)
  double angle_rmse_rad = 0, angle_max_error_rad = 0;  ///< over all joints, after settle_s (the joint problem)
  double command_total_variation = 0;         ///< sum |u_k - u_{k-1}| / n_act [V]
  double valve_range_fraction = 0;            ///< (max u - min u) / 10 V (the valve's [-5, 5] V), mean over actuators
  double compute_ms_p50 = 0, compute_ms_p99 = 0, compute_ms_max = 0;
  int deadline_misses = 0;                    ///< plans longer than one tick
  int safe_replies = 0;
  std::string plant;
};

/// Per-tick record of a run (what the reports draw), filled when a trace is asked for.
struct ClosedLoopTrace {
  std::vector<double> t;
  std::vector<std::vector<double>> p_kPa, pdes_kPa, u;  ///< [actuator][tick]
  std::vector<std::vector<double>> theta_rad, theta_des_rad;  ///< [joint][tick] (the joint problem)
  std::vector<double> compute_ms;  ///< every plan's compute time, in the order planned
};

ClosedLoopMetrics RunClosedLoop(Controller& c, Plant& plant, const ClosedLoopOptions& o, ClosedLoopTrace* trace = nullptr);

/// Lead of the command before each reference step: for every instant where
/// p_des jumps by more than `jump_kPa`, how long before it u first moves by
/// more than `move_v` from its value one second before [ms]; mean over steps
/// (negative: moved only after the step).
double MeanAnticipationMs(const ClosedLoopTrace& tr, int actuator, double jump_kPa = 30, double move_v = 0.02);

/// The plant a simulated closed loop of `c` runs against: "model" (the
/// planning model) or the simulated rig, where a joint's two muscles drive one
/// joint of the rig's hand and chamber problems get volume-locked chambers,
/// ticking at 1 / dt. Shared by closed-loop sweeps and the Python binding.
std::unique_ptr<Plant> MakeClosedLoopPlant(const std::string& plant, const ProblemConfig& config,
                                           const Controller& c);

}  // namespace pneuma
