// `pneuma sweep STUDY.yaml [--out results.jsonl] [--jobs J] [--shard I/N] [--latency measured|0|MS]
//   [--report DIR] [--force] [--emit-slurm DIR --shards N]`
#include <fmt/core.h>
#include <unistd.h>

#include <climits>
#include <filesystem>
#include <string>
#include <vector>

#include "pneuma/runners/cli/commands.h"
#include "pneuma/common/output_guard.h"
#include "pneuma/runners/studies/report_runner.h"
#include "pneuma/runners/studies/sweep.h"

namespace pneuma::cli {
namespace {

struct SweepOptions {
  std::string study, out = "sweep.jsonl", shard = "0/1", latency, report, emit_slurm;
  int jobs = 1, shards = 3;
  bool force = false, quiet = false;
};

// The files EmitSlurm (runners/sweep.h) writes into --emit-slurm DIR.
const std::vector<std::string>& SlurmFileNames() {
  static const std::vector<std::string> names = {"sweep_array.sbatch", "merge.sbatch", "submit.sh"};
  return names;
}

std::string SelfPath() {
  char self[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  return n > 0 ? std::string(self, static_cast<size_t>(n)) : std::string("pneuma");
}

void RunSweepCommand(const SweepOptions& o) {
  SweepSpec spec = LoadSweepFile(o.study);
  if (!o.latency.empty()) spec.latency = o.latency;
  if (!o.emit_slurm.empty()) {
    GuardOutputDir(o.emit_slurm, SlurmFileNames(), o.force);
    fmt::print("slurm: submit with {}\n", EmitSlurm(spec, o.study, o.emit_slurm, o.shards, SelfPath()));
    return;
  }
  RunOptions run;
  run.out = o.out;
  run.jobs = o.jobs;
  run.progress = !o.quiet;
  ParseShard(o.shard, run.shard_index, run.shard_count);
  if (o.jobs < 1) throw std::invalid_argument("--jobs: expected >= 1");
  GuardOutputDir(o.report, ReportFileNames(), o.force);  // --out resumes; the report is refused up front
  run.start_over = o.force;  // the output file is emptied under its lock, never deleted
  const auto entries = EnumerateSweep(spec);
  const RunSummary s = RunSweep(spec, entries, run);
  for (const auto& w : s.warnings) fmt::print(stderr, "sweep: warning: {}\n", w);
  fmt::print("sweep: {} entries in this shard, {} already in {}, {} run, {} not converged\n", s.total, s.already,
             o.out, s.ran, s.failed);
  if (!o.report.empty()) fmt::print("report: {}\n", MakeReport({o.out}, o.report, o.force));
}

}  // namespace

void AddSweepCommand(CLI::App& app) {
  auto o = std::make_shared<SweepOptions>();
  auto* cmd = app.add_subcommand("sweep", "Grid study over problem and solver keys, open or closed loop");
  cmd->add_option("study", o->study, "Study YAML with a sweep: {key: [values]} grid")->required();
  cmd->add_option("--out", o->out, "Result lines (.jsonl), appended; finished entries are skipped");
  cmd->add_option("--jobs", o->jobs, "Entries run in parallel (threads)");
  cmd->add_option("--shard", o->shard, "Run only slice I of N (I/N)");
  cmd->add_option("--latency", o->latency, "Closed loop policy delay: measured, 0 or MS");
  cmd->add_option("--report", o->report, "Write the report into this directory");
  cmd->add_option("--emit-slurm", o->emit_slurm, "Write a Slurm array job + merge job into DIR instead of running");
  cmd->add_option("--shards", o->shards, "Shards of the Slurm array (default 3)");
  cmd->add_flag("--force", o->force,
               "Start over: delete an existing --out file, and replace an existing --report or --emit-slurm scripts");
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->callback([o] { RunSweepCommand(*o); });
}

}  // namespace pneuma::cli
