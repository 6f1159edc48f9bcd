#include "pneuma/runners/studies/expected_cost.h"
#include "pneuma/runners/studies/compare.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>

#include "pneuma/problems/build_problem.h"
#include "pneuma/runners/studies/result_io.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {

namespace {

nlohmann::json RunEntry(const StudySpec& spec, const StudyEntry& e, const Problem& problem) {
  auto solver = MakeSolver(e.solver);
  auto it = spec.settings.find(e.solver);
  if (it != spec.settings.end())
    for (const auto& [k, v] : it->second) solver->Set(k, v);
  nlohmann::json line;
  try {
    solver->Setup(problem);
    const SolveResult& r = solver->Solve(problem);
    line = ResultToJson(problem, *solver, r);
  } catch (const std::exception& ex) {
    line = FailedResultJson(problem.name, e.solver, ex.what());
    line["settings"] = solver->DescribeSettings();
  }
  return line;
}

}  // namespace

RunSummary RunStudy(const StudySpec& spec, const std::vector<StudyEntry>& entries, const RunOptions& o) {
  // Problems are built once and shared read-only by the workers.
  std::vector<Problem> problems;
  for (const auto& p : spec.problems) problems.push_back(BuildProblem(p.config));
  std::vector<KeyedEntry> keyed;
  for (const auto& e : entries)
    keyed.push_back({e.index, e.key, ExpectedSolveCost(spec.problems[e.problem].config, e.solver)});
  const nlohmann::json common = {
      {"study", {{"name", spec.name}, {"hash", StudyHash(spec)}, {"n_entries", entries.size()}}}};
  return RunKeyedEntries(spec.name, keyed, o,
                         [&](size_t i) {
                           const StudyEntry& e = entries[i];
                           nlohmann::json line = RunEntry(spec, e, problems[e.problem]);
                           line["repeat"] = e.repeat;
                           line["problem_label"] = spec.problems[e.problem].label;
                           line["problem_hash"] = spec.problems[e.problem].hash;
                           CompleteRecord(line, spec.problems[e.problem].config);
                           return line;
                         },
                         common);
}

nlohmann::json SkippedLine(const StudySpec& spec, const SkippedPair& pair, size_t n_entries) {
  const StudyProblem& p = spec.problems[pair.problem];
  nlohmann::json line = {{"solver", pair.solver},
                         {"problem", p.config.name},
                         {"status", "skipped"},
                         {"status_detail", "skipped"},
                         {"message", pair.reason},
                         {"problem_label", p.label},
                         {"problem_hash", p.hash},
                         {"key", HashHex(p.hash + "|" + pair.solver + "|skipped")},
                         {"study", {{"name", spec.name}, {"hash", StudyHash(spec)}, {"n_entries", n_entries}}}};
  CompleteRecord(line, p.config);
  return line;
}

std::string FormatTable(const std::vector<Candidate>& cands, const RankRule& rule) {
  std::map<std::string, double> best;
  for (const auto& c : cands)
    if (c.excluded.empty() && std::isfinite(c.cost))
      best[c.problem] = best.count(c.problem) ? std::min(best[c.problem], c.cost) : c.cost;
  std::string out = fmt::format("{:<18} {:<13} {:<15} {:>16} {:>10} {:>10} {:>6} {:>10} {:>10}  {}\n", "problem",
                                "solver", "status", "J", "gap %", "violation", "iters", "ms/iter", "total ms", "");
  std::string last;
  for (const auto& c : cands) {
    if (!last.empty() && c.problem != last) out += "\n";
    last = c.problem;
    const double gap = best.count(c.problem) && std::isfinite(c.cost)
                           ? 100.0 * (c.cost - best[c.problem]) / std::max(std::abs(best[c.problem]), 1e-300)
                           : std::nan("");
    const double per_iter = c.iterations > 0 ? c.median_ms / c.iterations : c.median_ms;
    const std::string note = c.winner ? "<- winner (" + rule.text + ")" : c.excluded.empty() ? "" : "not ranked: " + c.excluded;
    out += fmt::format("{:<18} {:<13} {:<15} {:>16.10g} {:>10.3g} {:>10.2g} {:>6} {:>10.4f} {:>10.3f}  {}\n",
                       c.problem, c.solver, c.status_detail, c.cost, gap, c.max_violation, c.iterations, per_iter,
                       c.median_ms, note);
  }
  return out;
}

}  // namespace pneuma
