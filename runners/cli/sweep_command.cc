// `pneuma sweep STUDY.yaml [--out results.jsonl] [--jobs J] [--shard I/N] [--latency measured|0|MS]
//   [--report DIR] [--force] [--emit-slurm DIR --shards N]`
#include <fmt/core.h>
#include <unistd.h>

#include <climits>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "pneuma/runners/cli/commands.h"
#include "pneuma/common/output_file.h"
#include "pneuma/common/output_guard.h"
#include "pneuma/runners/studies/report_runner.h"
#include "pneuma/runners/studies/result_reader.h"
#include "pneuma/runners/studies/sweep.h"
#include "pneuma/runners/studies/winner.h"

namespace pneuma::cli {
namespace {

struct SweepOptions {
  std::string study, out = "sweep.jsonl", shard = "0/1", latency, report, emit_slurm, pareto, rule;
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

// --rule, else the study's rule; a closed-loop-only sweep that names none is
// judged on tracking (best-cost ranks open-loop solves only).
std::string SweepRule(const SweepSpec& spec, const std::string& flag) {
  if (!flag.empty()) return flag;
  const bool closed_only = spec.modes.size() == 1 && spec.modes[0] == "closed_loop";
  return closed_only && !spec.study.rule_given ? "tracking" : spec.study.rule;
}

// The winner file is derived from --out (this sweep's lines in it): rewritten by every run.
void WriteWinnerFile(const SweepSpec& spec, const RankRule& rule, const std::string& out) {
  const std::string hash = SweepHash(spec);
  std::vector<nlohmann::json> mine;
  for (auto& l : ReadResultFile(out).lines)
    if (l.contains("study") && l["study"].value("hash", "") == hash) mine.push_back(std::move(l));
  std::vector<Candidate> cands = GroupCandidates(mine);
  ChooseWinners(cands, rule, spec.study.feasibility_tolerance);
  const nlohmann::json study = {{"name", spec.study.name}, {"hash", hash}, {"results", out}, {"origin", spec.origin}};
  const nlohmann::json file = WinnerFileJson(cands, rule, spec.study.feasibility_tolerance, study);
  const std::string path = WinnerPathFor(out);
  WriteFileAtomic(path, file.dump(2) + "\n", /*force=*/true);  // derived from --out: rewritten every run
  for (const auto& [problem, w] : file["winners"].items())
    fmt::print("winner ({}): {}: {}\n", rule.text, problem,
               std::find_if(cands.begin(), cands.end(), [&](const Candidate& c) {
                 return c.winner && c.problem == problem;
               })->Label());
  if (file["winners"].empty()) fmt::print("winner ({}): none (see the exclusions in {})\n", rule.text, path);
  fmt::print("winner file: {}\n", path);
}

void RunSweepCommand(const SweepOptions& o) {
  SweepSpec spec = LoadSweepFile(o.study);
  if (!o.latency.empty()) spec.latency = o.latency;
  if (!o.emit_slurm.empty()) {
    GuardOutputDir(o.emit_slurm, SlurmFileNames(), o.force);
    fmt::print("slurm: submit with {}\n", EmitSlurm(spec, o.study, o.emit_slurm, o.shards, SelfPath(), o.force));
    return;
  }
  RunOptions run;
  run.out = o.out;
  run.jobs = o.jobs;
  run.progress = !o.quiet;
  ParseShard(o.shard, run.shard_index, run.shard_count);
  if (o.jobs < 1) throw std::invalid_argument("--jobs: expected >= 1");
  const RankRule rule = RankRule::Parse(SweepRule(spec, o.rule));
  // --out resumes and the report is derived from it: a rerun refreshes both;
  // --force empties the output file under its lock, never deletes it.
  CreateParentFolder(o.out);
  run.start_over = o.force;
  const auto entries = EnumerateSweep(spec);
  const RunSummary s = RunSweep(spec, entries, run);
  for (const auto& w : s.warnings) fmt::print(stderr, "sweep: warning: {}\n", w);
  fmt::print("sweep: {} entries{}, {} already in {}, {} run, {} not converged\n", s.total,
             run.shard_count > 1 ? " in this shard" : "", s.already, o.out, s.ran, s.failed);
  WriteWinnerFile(spec, rule, o.out);
  if (!o.report.empty()) fmt::print("report: {}\n", MakeReport({o.out}, o.report, o.pareto, /*force=*/true));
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
  cmd->add_option("--report", o->report, "Write the report into this directory (re-derived from --out on every run)");
  cmd->add_option("--pareto", o->pareto, "Pareto plot axes X,Y: metric names, e.g. rmse_kPa,command_total_variation (default: by the swept keys)");
  cmd->add_option("--rule", o->rule,
                  "Winner rule: best-cost, realtime:MS (open loop), tracking, tracking-within:MS (closed loop); "
                  "default: the study's, tracking for a closed-loop-only sweep");
  cmd->add_option("--emit-slurm", o->emit_slurm, "Write a Slurm array job + merge job into DIR instead of running");
  cmd->add_option("--shards", o->shards, "Shards of the Slurm array (default 3)");
  cmd->add_flag("--force", o->force,
               "Start over: delete an existing --out file, and replace existing --emit-slurm scripts");
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->callback([o] { RunSweepCommand(*o); });
}

}  // namespace pneuma::cli
