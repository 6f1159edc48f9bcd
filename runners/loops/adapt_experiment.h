#pragma once
// `pneuma experiment adapt` (docs/adaptation.md, "Experiment"): the MPC
// planning with the default parametric constants, over UDP at 200 Hz, against
// the simulated rig (a separate process) whose valve is unlike the planning
// model's: a_max -25 %, u0 +0.05 V, a seal leak of 1e-8 m^2 and a compressor
// that sags. Sine, random and jump targets, each run without and with
// --adapt from the same rig seed. Writes OUT/adapt.jsonl (one line per run:
// the loop summary, RMSE per 5 s window, the adaptation's decisions),
// OUT/adapt-windows.csv, OUT/adapt-<target>.csv (the adapt logs) and
// OUT/adapt-rig.yaml; prints the goals with the measured numbers.
#include <string>

#include "pneuma/runners/loops/experiments.h"

namespace pneuma {

/// Runs it; returns the path of OUT/adapt.jsonl. Throws on a failed run.
std::string RunAdaptExperiment(const ExperimentOptions& o, const std::string& out_jsonl);

}  // namespace pneuma
