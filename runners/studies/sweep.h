#pragma once
// Grids over problem-file and solver-setting keys, solved open loop or run
// closed loop (receding horizon in simulated time), with the compare runner's
// resumable, sharded, parallel execution.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pneuma/runners/studies/entry_runner.h"
#include "pneuma/runners/studies/study.h"

namespace pneuma {

struct SweepAxis {
  std::string key;                  ///< a problem-file key (horizon.N, cost.alpha_u...) or solver.KEY
  std::vector<std::string> values;  ///< as written in the file
};

struct SweepSpec {
  StudySpec study;                  ///< problems, solvers, repeat, settings, name
  std::vector<SweepAxis> axes;
  std::vector<std::string> modes = {"open_loop"};  ///< open_loop | closed_loop
  // closed_loop: {duration_s, settle_s, latency, plant}
  double duration_s = 2.0, settle_s = 0.25;
  std::string latency = "measured";  ///< measured | 0 | MS
  std::string plant = "rig";         ///< rig (simulated rig, lockstep) | model (the planning model)
  std::string origin;
};

/// A study file with `sweep: {key: [values...]}` (non-empty), optional
/// `modes: [open_loop, closed_loop]` and `closed_loop: {duration_s, settle_s,
/// latency, plant}`. Throws naming the file and key.
SweepSpec LoadSweepFile(const std::string& path);

struct SweepEntry {
  int index = 0;
  int problem = 0;
  std::string solver, mode;
  std::vector<int> point;  ///< value index per axis
  int repeat = 0;
  std::string key;
};

std::vector<SweepEntry> EnumerateSweep(const SweepSpec& spec);
std::string SweepHash(const SweepSpec& spec);
RunSummary RunSweep(const SweepSpec& spec, const std::vector<SweepEntry>& entries, const RunOptions& o);

/// Writes DIR/sweep_array.sbatch (--array=0-(N-1), one shard each),
/// DIR/merge.sbatch and DIR/submit.sh (the merge depends on the array with
/// --dependency=afterok), each whole or not at all; force: they may replace
/// regular files. Returns the path of submit.sh.
std::string EmitSlurm(const SweepSpec& spec, const std::string& study_path, const std::string& dir, int shards,
                      const std::string& pneuma_binary, bool force);

}  // namespace pneuma
