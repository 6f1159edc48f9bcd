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
  for (const auto& e : entries) keyed.push_back({e.index, e.key});
  const nlohmann::json common = {
      {"study", {{"name", spec.name}, {"hash", StudyHash(spec)}, {"n_entries", entries.size()}}}};
  return RunKeyedEntries(spec.name, keyed, o,
                         [&](size_t i) {
                           const StudyEntry& e = entries[i];
                           nlohmann::json line = RunEntry(spec, e, problems[e.problem]);
                           line["repeat"] = e.repeat;
                           line["problem_label"] = spec.problems[e.problem].label;
                           line["problem_hash"] = spec.problems[e.problem].hash;
                           return line;
                         },
                         common);
}

RankRule RankRule::Parse(const std::string& text) {
  RankRule r;
  r.text = text;
  if (text == "best-cost") return r;
  const std::string prefix = "realtime:";
  if (text.rfind(prefix, 0) == 0) {
    try {
      size_t used = 0;
      r.budget_ms = std::stod(text.substr(prefix.size()), &used);
      if (used == text.size() - prefix.size() && r.budget_ms > 0 && std::isfinite(r.budget_ms)) {
        r.realtime = true;
        return r;
      }
    } catch (const std::exception&) {
    }
  }
  throw std::invalid_argument(fmt::format("--rule: expected best-cost or realtime:BUDGET_MS (> 0), got '{}'", text));
}

namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

std::vector<TableRow> Summarize(const std::vector<nlohmann::json>& lines, const RankRule& rule) {
  // Group by (problem, solver) in first-seen order; duplicate keys count once.
  std::vector<std::pair<std::string, std::string>> order;
  std::map<std::pair<std::string, std::string>, std::vector<const nlohmann::json*>> groups;
  std::set<std::string> keys;
  for (const auto& l : lines) {
    if (l.contains("key")) {
      if (!keys.insert(l["key"].get<std::string>()).second) continue;
    }
    auto id = std::make_pair(l.value("problem", std::string("?")), l.value("solver", std::string("?")));
    if (!groups.count(id)) order.push_back(id);
    groups[id].push_back(&l);
  }
  std::vector<TableRow> rows;
  for (const auto& id : order) {
    const auto& g = groups[id];
    TableRow row;
    row.problem = id.first;
    row.solver = id.second;
    row.repeats = static_cast<int>(g.size());
    const nlohmann::json& first = *g.front();
    row.status = first.value("status", std::string("error"));
    row.cost = first.contains("cost") && first["cost"].is_number() ? first["cost"].get<double>() : std::nan("");
    row.iterations = first.value("iterations", 0);
    row.settings = first.value("settings", nlohmann::json::object());
    std::vector<double> ms;
    for (const auto* l : g) ms.push_back(1e3 * l->value("solve_time_s", 0.0));
    row.median_ms = Median(ms);
    row.min_ms = *std::min_element(ms.begin(), ms.end());
    row.ms_per_iteration = row.iterations > 0 ? row.median_ms / row.iterations : row.median_ms;
    rows.push_back(row);
  }
  // Gap and winner per problem.
  std::map<std::string, double> best;
  for (const auto& r : rows)
    if (r.status == "converged" && std::isfinite(r.cost))
      best[r.problem] = best.count(r.problem) ? std::min(best[r.problem], r.cost) : r.cost;
  std::map<std::string, int> winner;
  for (size_t i = 0; i < rows.size(); ++i) {
    TableRow& r = rows[i];
    r.gap_percent = best.count(r.problem) && std::isfinite(r.cost)
                        ? 100.0 * (r.cost - best[r.problem]) / std::max(std::abs(best[r.problem]), 1e-300)
                        : std::nan("");
    const bool eligible = r.status == "converged" && std::isfinite(r.cost) && (!rule.realtime || r.median_ms <= rule.budget_ms);
    if (!eligible) continue;
    auto it = winner.find(r.problem);
    if (it == winner.end()) {
      winner[r.problem] = static_cast<int>(i);
      continue;
    }
    const TableRow& w = rows[it->second];
    const double tol = 1e-6 * std::max(std::abs(w.cost), 1e-300);
    const bool better = r.cost < w.cost - tol || (std::abs(r.cost - w.cost) <= tol && r.median_ms < w.median_ms);
    if (better) it->second = static_cast<int>(i);
  }
  for (const auto& [p, i] : winner) rows[i].winner = true;
  return rows;
}

std::string FormatTable(const std::vector<TableRow>& rows, const RankRule& rule) {
  std::string out = fmt::format("{:<18} {:<13} {:<15} {:>16} {:>10} {:>6} {:>10} {:>10} {:>10}  {}\n", "problem",
                                "solver", "status", "J", "gap %", "iters", "ms/iter", "total ms", "min ms", "");
  std::string last;
  for (const auto& r : rows) {
    if (!last.empty() && r.problem != last) out += "\n";
    last = r.problem;
    out += fmt::format("{:<18} {:<13} {:<15} {:>16.10g} {:>10.3g} {:>6} {:>10.4f} {:>10.3f} {:>10.3f}  {}\n",
                       r.problem, r.solver, r.status, r.cost, r.gap_percent, r.iterations, r.ms_per_iteration,
                       r.median_ms, r.min_ms, r.winner ? "<- winner (" + rule.text + ")" : "");
  }
  return out;
}

nlohmann::json WinnerJson(const std::vector<TableRow>& rows, const RankRule& rule) {
  nlohmann::json winners = nlohmann::json::object();
  for (const auto& r : rows)
    if (r.winner)
      winners[r.problem] = {{"solver", r.solver}, {"settings", r.settings}, {"cost", r.cost}, {"median_ms", r.median_ms}};
  return {{"rule", rule.text}, {"winners", winners}};
}

}  // namespace pneuma
