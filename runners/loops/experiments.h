#pragma once
// The experiments of the real-time issue, each one command:
//   mpc-vs-pidf  MPC and PIDF on one volume-locked chamber of the simulated rig
//                (lockstep): sine, random and jump references; RMSE ratio and
//                the anticipation lead.
//   robustness   plan with the volume-locked, leak-free parametric model; run
//                on locked chambers and on moving, leaking muscles; RMSE growth.
//   hand         40 muscles on 20 joints at 200 Hz for 60 s over UDP, the rig
//                as a separate process: deadline misses, latency and lag.
//   commanded    chamber-sine over UDP with a commander streaming jump targets
//                (`pneuma command`) on the reference channel: tracking of the
//                streamed target, REFERENCEs accepted (docs/reference-channel.md).
#include <string>

namespace pneuma {

struct ExperimentOptions {
  std::string name;
  std::string out_dir = "out/experiments";
  double duration_s = 0;  ///< 0: the experiment's default
  std::string solver = "boxddp";
  std::string pneuma_binary;  ///< for `hand`: the executable to start the rig with
};

/// Runs it, prints a table, writes OUT/NAME.jsonl (one closed-loop line per
/// run, with metrics and trajectories) and returns the path. Throws on an
/// unknown name (listing the valid ones).
std::string RunExperiment(const ExperimentOptions& o);

}  // namespace pneuma
