#include "pneuma/common/output_file.h"
#include "pneuma/runners/studies/expected_cost.h"
#include "pneuma/runners/studies/sweep.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "pneuma/common/yaml_reader.h"
#include "pneuma/hardware/sim/rig_config.h"
#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/problem_file.h"
#include "pneuma/runners/control/closed_loop.h"
#include "pneuma/runners/control/deploy_config.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/rig_plant.h"
#include "pneuma/runners/studies/result_io.h"
#include "pneuma/runners/studies/winner.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

using yaml::Bound;
using yaml::MapReader;

// More grid entries than this is a typo, not a study (each is a solve).
constexpr double kMaxSweepEntries = 1e6;

bool IsSolverKey(const std::string& key) { return key.rfind("solver.", 0) == 0; }

// The problem with the grid point's problem-file keys applied (the same
// function applies a winner's grid when it is deployed).
ProblemConfig ApplyProblemKeys(const SweepSpec& spec, const SweepEntry& e) {
  std::vector<std::pair<std::string, std::string>> keys;
  for (size_t a = 0; a < spec.axes.size(); ++a)
    if (!IsSolverKey(spec.axes[a].key)) keys.emplace_back(spec.axes[a].key, spec.axes[a].values[e.point[a]]);
  return ApplyProblemOverrides(spec.study.problems[e.problem].config, keys,
                               fmt::format("{} (sweep point {})", spec.origin, e.index));
}

// The entry's prior cost for the progress ETA (a bad point costs nothing: it fails at once).
double ExpectedEntryCost(const SweepSpec& spec, const SweepEntry& e) {
  try {
    const ProblemConfig c = ApplyProblemKeys(spec, e);
    return e.mode == "open_loop" ? ExpectedSolveCost(c, e.solver) : ExpectedClosedLoopCost(c, e.solver, spec.duration_s);
  } catch (const std::exception&) {
    return 1e-3;
  }
}

std::unique_ptr<Solver> MakeEntrySolver(const SweepSpec& spec, const SweepEntry& e) {
  auto solver = MakeSolver(e.solver);
  auto it = spec.study.settings.find(e.solver);
  if (it != spec.study.settings.end())
    for (const auto& [k, v] : it->second) solver->Set(k, v);
  for (size_t a = 0; a < spec.axes.size(); ++a)
    if (IsSolverKey(spec.axes[a].key)) solver->Set(spec.axes[a].key.substr(7), spec.axes[a].values[e.point[a]]);
  return solver;
}

nlohmann::json RunOpenLoop(const ProblemConfig& config, Solver& solver) {
  const Problem p = BuildProblem(config);
  if (auto why = solver.ExplainUnsupported(p); !why.empty()) return FailedResultJson(p.name, solver.name(), why);
  solver.Setup(p);
  return ResultToJson(p, solver, solver.Solve(p));
}

nlohmann::json RunClosedLoopEntry(const SweepSpec& spec, const ProblemConfig& config, std::unique_ptr<Solver> solver) {
  const std::string solver_name = solver->name();
  const nlohmann::json settings = TypedSettings(solver->DescribeSettings());
  MpcSettings ms;
  PlannerSettingsFromSolver(solver->settings(), ms);
  MpcController mpc(config, std::move(solver), ms);
  std::unique_ptr<Plant> plant = MakeClosedLoopPlant(spec.plant, config, mpc);
  ClosedLoopOptions o;
  o.duration_s = spec.duration_s;
  o.settle_s = spec.settle_s;
  o.latency = LatencyModel::Parse(spec.latency);
  ClosedLoopTrace trace;
  const ClosedLoopMetrics m = RunClosedLoop(mpc, *plant, o, &trace);
  bool in_bounds = true;
  for (const auto& u : trace.u)
    for (double v : u) in_bounds = in_bounds && v >= config.u_min - 1e-12 && v <= config.u_max + 1e-12;
  nlohmann::json j = ClosedLoopToJson(m, trace, mpc.n_joints() > 0, o.settle_s);
  j["solver"] = solver_name;
  j["problem"] = config.name;
  j["status"] = "converged";  // the run completed (the study runner counts other statuses as failed)
  j["settings"] = settings;
  j["solve_time_s"] = m.compute_ms_p50 * 1e-3;
  j["metrics"]["loop_rate_hz"] = 1.0 / config.dt;
  j["metrics"]["commands_in_bounds"] = in_bounds;
  j["N"] = config.N;
  j["dt"] = config.dt;
  return j;
}

void ReadAxes(const MapReader& top, SweepSpec& spec) {
  const auto sweep = top.SubAnyKeys("sweep", "problem-file keys or solver.KEY as keys ({key: [values...]})");
  if (!sweep || sweep->entries().empty())
    top.FailAt("sweep", "expected a non-empty mapping {key: [values...]} (an empty grid has nothing to run)");
  for (const yaml::Entry& e : sweep->entries()) {
    SweepAxis axis;
    axis.key = e.key;
    sweep->Strings(e.key, axis.values, "scalar values");
    spec.axes.push_back(std::move(axis));
  }
}

void ReadModes(const MapReader& top, SweepSpec& spec) {
  if (!top.Strings("modes", spec.modes, "modes (open_loop, closed_loop)")) return;
  for (const auto& m : spec.modes)
    if (m != "open_loop" && m != "closed_loop")
      top.FailAt("modes", fmt::format("expected open_loop or closed_loop, got '{}'", m));
}

void ReadClosedLoop(const MapReader& top, SweepSpec& spec) {
  const auto cl = top.Sub("closed_loop", {"duration_s", "settle_s", "latency", "plant"});
  if (!cl) return;
  cl->Number("duration_s", spec.duration_s, Bound::kPositive, "s");
  cl->Number("settle_s", spec.settle_s, Bound::kNonNegative, "s");
  cl->String("latency", spec.latency, "measured, 0 or a number of ms");
  cl->String("plant", spec.plant, "rig or model");
  if (!(spec.settle_s < spec.duration_s))
    cl->FailAt("settle_s", fmt::format("expected 0 <= settle_s < duration_s ({} s), got {}", spec.duration_s, spec.settle_s));
  if (spec.plant != "rig" && spec.plant != "model")
    cl->FailAt("plant", fmt::format("expected rig or model, got '{}'", spec.plant));
  try {
    LatencyModel::Parse(spec.latency);
  } catch (const std::invalid_argument& e) {
    cl->FailAt("latency", e.what());
  }
}

}  // namespace

SweepSpec LoadSweepFile(const std::string& path) {
  SweepSpec spec;
  spec.origin = path;
  const std::string text = ReadStudyText(path);
  spec.study = ParseStudyYaml(text, path, std::filesystem::path(path).parent_path().string());
  // The study keys are checked by ParseStudyYaml; this reads the sweep's own.
  const yaml::Source src{path, ""};
  const MapReader top(src, "", yaml::LoadDocument(src, text, "study keys"), YAML::Mark::null_mark(), kStudyFileKeys);
  ReadAxes(top, spec);
  ReadModes(top, spec);
  ReadClosedLoop(top, spec);
  const auto Fail = [&](const char* key, const std::string& msg) { yaml::Fail(src, key, msg); };
  if (spec.study.problems.empty()) Fail("problems", "expected at least one problem");
  if (spec.study.solvers.empty()) Fail("solvers", "expected at least one solver");
  double entries = static_cast<double>(spec.study.problems.size() * spec.study.solvers.size() * spec.modes.size()) *
                   spec.study.repeat;
  for (const auto& a : spec.axes) entries *= static_cast<double>(a.values.size());
  if (entries > kMaxSweepEntries)
    Fail("sweep", fmt::format("the grid has {:.3g} entries (problems x solvers x modes x repeat x every axis); "
                                    "expected at most {:.0f}", entries, kMaxSweepEntries));
  // Check every grid point now: a bad value fails before anything runs.
  for (const auto& e : EnumerateSweep(spec)) {
    ApplyProblemKeys(spec, e);
    MakeEntrySolver(spec, e);
  }
  return spec;
}

std::vector<SweepEntry> EnumerateSweep(const SweepSpec& spec) {
  std::vector<SweepEntry> out;
  std::vector<int> point(spec.axes.size(), 0);
  size_t points = 1;
  for (const auto& a : spec.axes) points *= a.values.size();
  for (size_t pi = 0; pi < spec.study.problems.size(); ++pi)
    for (const auto& solver : spec.study.solvers)
      for (const auto& mode : spec.modes)
        for (size_t g = 0; g < points; ++g) {
          size_t rest = g;
          std::string grid_text;
          for (size_t a = spec.axes.size(); a-- > 0;) {
            point[a] = static_cast<int>(rest % spec.axes[a].values.size());
            rest /= spec.axes[a].values.size();
          }
          for (size_t a = 0; a < spec.axes.size(); ++a) grid_text += spec.axes[a].key + "=" + spec.axes[a].values[point[a]] + ";";
          for (int r = 0; r < spec.study.repeat; ++r) {
            SweepEntry e;
            e.index = static_cast<int>(out.size());
            e.problem = static_cast<int>(pi);
            e.solver = solver;
            e.mode = mode;
            e.point = point;
            e.repeat = r;
            e.key = HashHex(spec.study.problems[pi].hash + "|" + solver + "|" + mode + "|" + grid_text + "|" +
                            std::to_string(r));
            out.push_back(std::move(e));
          }
        }
  return out;
}

std::string SweepHash(const SweepSpec& spec) {
  std::string text = StudyHash(spec.study) + "|" + spec.latency + "|" + spec.plant + fmt::format("|{}|{}", spec.duration_s, spec.settle_s);
  for (const auto& m : spec.modes) text += "|" + m;
  for (const auto& a : spec.axes) {
    text += "|" + a.key;
    for (const auto& v : a.values) text += "," + v;
  }
  return HashHex(text);
}

RunSummary RunSweep(const SweepSpec& spec, const std::vector<SweepEntry>& entries, const RunOptions& o) {
  std::vector<KeyedEntry> keyed;
  for (const auto& e : entries) keyed.push_back({e.index, e.key, ExpectedEntryCost(spec, e)});
  const nlohmann::json common = {
      {"study", {{"name", spec.study.name}, {"hash", SweepHash(spec)}, {"n_entries", entries.size()}}}};
  const nlohmann::json closed_loop = {{"duration_s", spec.duration_s},
                                      {"settle_s", spec.settle_s},
                                      {"latency", spec.latency},
                                      {"plant", spec.plant}};
  return RunKeyedEntries(spec.study.name, keyed, o,
                         [&](size_t i) {
                           const SweepEntry& e = entries[i];
                           nlohmann::json line;
                           ProblemConfig config = spec.study.problems[e.problem].config;
                           try {
                             config = ApplyProblemKeys(spec, e);
                             auto solver = MakeEntrySolver(spec, e);
                             line = e.mode == "open_loop" ? RunOpenLoop(config, *solver)
                                                          : RunClosedLoopEntry(spec, config, std::move(solver));
                           } catch (const std::exception& ex) {
                             line = FailedResultJson(spec.study.problems[e.problem].config.name, e.solver, ex.what());
                           }
                           line["mode"] = e.mode;
                           line["repeat"] = e.repeat;
                           nlohmann::json grid = nlohmann::json::object();
                           for (size_t a = 0; a < spec.axes.size(); ++a) {
                             const std::string& v = spec.axes[a].values[e.point[a]];
                             nlohmann::json parsed = nlohmann::json::parse(v, nullptr, false);
                             grid[spec.axes[a].key] = parsed.is_discarded() ? nlohmann::json(v) : parsed;
                           }
                           line["grid"] = grid;
                           line["problem_hash"] = spec.study.problems[e.problem].hash;
                           if (e.mode == "closed_loop") line["closed_loop"] = closed_loop;
                           CompleteRecord(line, config);
                           return line;
                         },
                         common);
}

namespace {

// Single-quoted for bash: paths with spaces or quotes survive.
std::string ShellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// #SBATCH lines are parsed by sbatch, not by a shell: a value is safest
// without blanks or quotes, so the job name keeps only plain characters.
std::string JobName(const std::string& study) {
  std::string n = "pneuma-";
  for (char c : study) n += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.' ? c : '_';
  return n;
}

}  // namespace

std::string EmitSlurm(const SweepSpec& spec, const std::string& study_path, const std::string& dir, int shards,
                      const std::string& pneuma_binary, bool force) {
  if (shards < 1) throw std::invalid_argument("--shards: expected >= 1");
  if (std::filesystem::absolute(dir).string().find_first_of(" \t\n'\"") != std::string::npos)
    throw std::invalid_argument(fmt::format(
        "--emit-slurm: '{}': expected a directory path without blanks or quotes (#SBATCH lines cannot quote them)",
        std::filesystem::absolute(dir).string()));
  std::filesystem::create_directories(dir);
  const std::string abs_dir = std::filesystem::canonical(dir).string();
  const std::string study = std::filesystem::canonical(study_path).string();
  const std::string bin = ShellQuote(pneuma_binary);
  // Every path is absolute and the jobs start in DIR (--chdir), so the
  // scripts run from any submit directory and on any node sharing DIR.
  // Each script is written whole or not at all (common/output_file.h).
  std::ostringstream array, merge, submit_text;
  array << "#!/bin/bash\n"
        << "#SBATCH --job-name=" << JobName(spec.study.name) << "\n"
        << "#SBATCH --array=0-" << shards - 1 << "\n"
        << "#SBATCH --ntasks=1\n"
        << "#SBATCH --chdir=" << abs_dir << "\n"
        << "#SBATCH --output=" << abs_dir << "/shard_%a.log\n"
        << "# One shard of the sweep per array task; rerunning resumes.\n"
        << "exec " << bin << " sweep " << ShellQuote(study) << " --shard ${SLURM_ARRAY_TASK_ID}/" << shards
        << " --out " << abs_dir << "/shard_${SLURM_ARRAY_TASK_ID}.jsonl --quiet\n";
  merge << "#!/bin/bash\n"
        << "#SBATCH --job-name=" << JobName(spec.study.name) << "-merge\n"
        << "#SBATCH --ntasks=1\n"
        << "#SBATCH --chdir=" << abs_dir << "\n"
        << "#SBATCH --output=" << abs_dir << "/merge.log\n"
        << "exec " << bin << " merge " << abs_dir << "/merged.jsonl";
  for (int i = 0; i < shards; ++i) merge << " " << abs_dir << "/shard_" << i << ".jsonl";
  merge << " --force\n";
  submit_text << "#!/bin/bash\n"
              << "# Submits the shard array, then the merge once every shard succeeded; a failed\n"
              << "# shard cancels the merge. Arguments go to both sbatch calls (e.g. --partition=P).\n"
              << "set -euo pipefail\n"
              << "array=$(sbatch --parsable \"$@\" " << abs_dir << "/sweep_array.sbatch)\n"
              << "array=${array%%;*}\n"
              << "merge=$(sbatch --parsable \"$@\" --dependency=afterok:${array} --kill-on-invalid-dep=yes " << abs_dir
              << "/merge.sbatch)\n"
              << "echo \"submitted: array job ${array} (" << shards << " shards), merge job ${merge%%;*}; results in "
              << abs_dir << "/merged.jsonl\"\n";
  const std::string submit = abs_dir + "/submit.sh";
  WriteFileAtomic(abs_dir + "/sweep_array.sbatch", array.str(), force);
  WriteFileAtomic(abs_dir + "/merge.sbatch", merge.str(), force);
  WriteFileAtomic(submit, submit_text.str(), force);
  std::filesystem::permissions(submit, std::filesystem::perms::owner_all | std::filesystem::perms::group_read |
                                           std::filesystem::perms::group_exec | std::filesystem::perms::others_read |
                                           std::filesystem::perms::others_exec);
  return submit;
}

}  // namespace pneuma
