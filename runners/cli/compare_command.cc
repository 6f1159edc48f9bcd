// `pneuma compare [STUDY.yaml] [--problems a,b] [--solvers x,y] [--repeat K]
//  [--jobs J] [--out results.jsonl] [--report DIR] [--rule RULE] [--shard I/N] [--force]`
#include <fmt/core.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "pneuma/problems/registry.h"
#include "pneuma/runners/cli/commands.h"
#include "pneuma/runners/studies/compare.h"
#include "pneuma/common/output_file.h"
#include "pneuma/common/output_guard.h"
#include "pneuma/runners/studies/report_runner.h"
#include "pneuma/runners/studies/result_io.h"
#include "pneuma/runners/studies/result_reader.h"
#include "pneuma/solvers/registry.h"

namespace pneuma::cli {
namespace {

struct CompareOptions {
  std::string study;
  std::string problems, solvers;
  int repeat = 0;
  int jobs = 1;
  std::string out = "results.jsonl";
  std::string report, pareto;
  std::string rule;
  std::string shard = "0/1";
  bool force = false;
  bool wait = false;
  bool quiet = false;
};

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

void RunCompare(const CompareOptions& o) {
  StudySpec spec = o.study.empty() ? StudySpec{} : LoadStudyFile(o.study);
  if (!o.problems.empty()) {
    spec.problems.clear();
    for (const auto& p : SplitList(o.problems)) AddStudyProblem(spec, p);
  } else if (spec.problems.empty()) {
    for (const auto& p : ShippedProblems()) AddStudyProblem(spec, p.name);
  }
  if (!o.solvers.empty()) {
    spec.solvers = SplitList(o.solvers);
    for (const auto& s : spec.solvers) MakeSolver(s);  // unknown names list the valid ones
  } else if (spec.solvers.empty()) {
    spec.solvers = SolverNames();
  }
  if (o.repeat > 0) spec.repeat = o.repeat;
  if (!o.rule.empty()) spec.rule = o.rule;
  const RankRule rule = RankRule::Parse(spec.rule);
  if (o.jobs < 1) throw std::invalid_argument("--jobs: expected >= 1");
  RunOptions run;
  run.out = o.out;
  run.jobs = o.jobs;
  run.progress = !o.quiet;
  ParseShard(o.shard, run.shard_index, run.shard_count);
  // --out resumes (its documented meaning) and the report is derived from it:
  // a rerun refreshes both; --force starts over (the file is emptied under its
  // lock, never deleted). Folders are created as needed.
  CreateParentFolder(o.out);
  CheckOutputPath(o.out, true);  // a regular file or nothing (resumed under a lock)
  run.start_over = o.force;
  run.wait = o.wait;
  const std::string winner_path = WinnerPathFor(o.out);
  CheckOutputPath(winner_path, true);  // rewritten every run, but never a device or a folder

  std::vector<SkippedPair> skipped;
  const auto entries = EnumerateEntries(spec, &skipped);
  if (entries.empty()) throw std::invalid_argument("the study has no entries (no solver supports any of its problems)");
  const RunSummary summary = RunStudy(spec, entries, run);
  for (const auto& w : summary.warnings) fmt::print(stderr, "compare: warning: {}\n", w);
  fmt::print(stderr, "compare: {} entries{}, {} already in {}, {} run, {} not converged\n",
             summary.total, run.shard_count > 1 ? " in this shard" : "", summary.already, o.out, summary.ran,
             summary.failed);

  // Rank this study's lines (the file may hold other studies too).
  const std::string hash = StudyHash(spec);
  std::vector<nlohmann::json> mine;
  std::set<std::string> keys;
  for (auto& l : ReadResultFile(o.out).lines)
    if (l.contains("study") && l["study"].value("hash", "") == hash) {
      if (l.contains("key") && l["key"].is_string()) keys.insert(l["key"].get<std::string>());
      mine.push_back(std::move(l));
    }
  // One line per pair the study does not run, written once (shard 0 writes them).
  for (const auto& s : skipped) {
    fmt::print(stderr, "compare: skipped {}/{}: {}\n", spec.problems[s.problem].config.name, s.solver, s.reason);
    const nlohmann::json line = SkippedLine(spec, s, entries.size());
    if (run.shard_index != 0 || keys.count(line["key"].get<std::string>())) continue;
    AppendJsonLine(o.out, line);
    mine.push_back(line);
  }
  std::vector<Candidate> cands = GroupCandidates(mine);
  ChooseWinners(cands, rule, spec.feasibility_tolerance);
  fmt::print("{}", FormatTable(cands, rule));
  // The winner file is derived from --out (all of this study's lines in it), so
  // every compare run rewrites it: documented, not guarded.
  const nlohmann::json study = {{"name", spec.name}, {"hash", hash}, {"results", o.out}};
  WriteFileAtomic(winner_path, WinnerFileJson(cands, rule, spec.feasibility_tolerance, study).dump(2) + "\n",
                  /*force=*/true);
  fmt::print("winner file: {}\n", winner_path);
  // The report is derived from --out: every run replaces it whole.
  if (!o.report.empty()) fmt::print("report: {}\n", MakeReport({o.out}, o.report, o.pareto, /*force=*/true));
}

}  // namespace

void AddCompareCommand(CLI::App& app) {
  auto o = std::make_shared<CompareOptions>();
  auto* cmd = app.add_subcommand("compare", "Batch solver comparison: every problem x solver, ranked");
  cmd->add_option("study", o->study, "Study YAML (problems, solvers, repeat, rule, settings)");
  cmd->add_option("--problems", o->problems, "Comma-separated problems (shipped names or files)");
  cmd->add_option("--solvers", o->solvers, "Comma-separated solvers");
  cmd->add_option("--repeat", o->repeat, "Solves per entry (default 3)");
  cmd->add_option("--jobs", o->jobs, "Entries run in parallel (threads)");
  cmd->add_option("--out", o->out, "Result lines (.jsonl), appended; finished entries are skipped on rerun");
  cmd->add_option("--report", o->report,
                 "Write the HTML/Markdown report into this directory (re-derived from --out on every run)");
  cmd->add_option("--pareto", o->pareto, "Pareto plot axes X,Y: metric names, e.g. rmse_kPa,command_total_variation (default: by the swept keys)");
  cmd->add_option("--rule", o->rule, "Winner rule: best-cost (default) or realtime:BUDGET_MS");
  cmd->add_option("--shard", o->shard, "Run only slice I of N (I/N)");
  cmd->add_flag("--force", o->force,
               "Start over: empty an existing --out file instead of resuming");
  cmd->add_flag("--wait", o->wait, "When another run is writing --out, wait for it instead of refusing");
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->callback([o] { RunCompare(*o); });
}

}  // namespace pneuma::cli
