#pragma once
// The experiments of the real-time issue, each one command:
//   mpc-vs-pidf  MPC and PIDF on one volume-locked chamber of the simulated rig
//                (lockstep): sine, random and jump references; RMSE ratio and
//                the anticipation lead.
//   robustness   plan with the volume-locked, leak-free parametric model; run
//                on locked chambers and on moving, leaking muscles; RMSE growth.
//   hand         40 muscles on 20 joints at 200 Hz for 60 s over UDP, the rig
//                as a separate process: deadline misses, latency and lag.
//   commanded    hand-40 over UDP following 20 joint torques a commander
//                (`pneuma command --generator gesture`) streams on the reference
//                channel, MPC then PIDF: pressure and torque tracking, reaction
//                latency, policy lag (docs/reference-channel.md).
//   adapt        runners/loops/adapt_experiment.h (docs/adaptation.md).
#include <string>

#include "pneuma/problems/problem_config.h"

namespace pneuma {

struct ExperimentOptions {
  std::string name;
  std::string out_dir = "out/experiments";
  double duration_s = 0;  ///< 0: the experiment's default
  std::string solver = "boxddp";
  std::string pneuma_binary;  ///< for `hand`: the executable to start the rig with
};

/// The experiments' jump target: chamber-sine with a jump reference
/// (150..550 kPa, a 50 kPa 1 Hz wobble, a jump every ~1 s, seed 3).
ProblemConfig ChamberJumpConfig();

/// Runs it, prints a table, writes OUT/NAME.jsonl (one closed-loop line per
/// run, with metrics and trajectories) and returns the path. Throws on an
/// unknown name (listing the valid ones).
std::string RunExperiment(const ExperimentOptions& o);

}  // namespace pneuma
