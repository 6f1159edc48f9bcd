#include "runners/compare.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "problems/build_problem.h"
#include "runners/machine_info.h"
#include "runners/progress.h"
#include "runners/result_io.h"
#include "runners/result_reader.h"
#include "solvers/registry.h"

namespace pneuma {

void ParseShard(const std::string& text, int& index, int& count) {
  const auto slash = text.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("");
    size_t a = 0, b = 0;
    index = std::stoi(text.substr(0, slash), &a);
    count = std::stoi(text.substr(slash + 1), &b);
    if (a != slash || b != text.size() - slash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw std::invalid_argument(fmt::format("--shard: expected I/N with integers, got '{}'", text));
  }
  if (count < 1 || index < 0 || index >= count)
    throw std::invalid_argument(fmt::format("--shard: expected 0 <= I < N, got {}/{}", index, count));
}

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
  RunSummary summary;
  // Resume: keys already written are done.
  ResultFile existing = ReadResultFile(o.out);
  summary.warnings = existing.warnings;
  std::set<std::string> done;
  for (const auto& l : existing.lines)
    if (l.contains("key") && l["key"].is_string()) done.insert(l["key"].get<std::string>());
  std::vector<const StudyEntry*> todo;
  for (const auto& e : entries) {
    if (e.index % o.shard_count != o.shard_index) continue;
    ++summary.total;
    if (done.count(e.key)) ++summary.already;
    else todo.push_back(&e);
  }
  // Problems are built once and shared read-only by the workers.
  std::vector<Problem> problems;
  for (const auto& p : spec.problems) problems.push_back(BuildProblem(p.config));
  const nlohmann::json machine = MachineInfo();
  const std::string revision = GitRevision(), study_hash = StudyHash(spec);
  Progress progress(fmt::format("{} shard {}/{}", spec.name, o.shard_index, o.shard_count),
                    static_cast<int>(todo.size()), o.progress);
  std::mutex write_mu;
  std::atomic<size_t> next{0};
  std::atomic<int> failed{0};
  auto worker = [&] {
    for (size_t i = next++; i < todo.size(); i = next++) {
      const StudyEntry& e = *todo[i];
      nlohmann::json line = RunEntry(spec, e, problems[e.problem]);
      line["key"] = e.key;
      line["repeat"] = e.repeat;
      line["entry_index"] = e.index;
      line["study"] = {{"name", spec.name}, {"hash", study_hash}, {"n_entries", entries.size()}};
      line["problem_label"] = spec.problems[e.problem].label;
      line["problem_hash"] = spec.problems[e.problem].hash;
      line["git_revision"] = revision;
      line["machine"] = machine;
      line["date"] = UtcNow();
      line["parallel_jobs"] = o.jobs;
      if (line.value("status", "error") != "converged") ++failed;
      {
        std::lock_guard<std::mutex> lock(write_mu);
        AppendJsonLine(o.out, line);
      }
      progress.Tick();
    }
  };
  const int jobs = std::max(1, std::min<int>(o.jobs, static_cast<int>(todo.size())));
  std::vector<std::thread> threads;
  for (int j = 1; j < jobs; ++j) threads.emplace_back(worker);
  worker();
  for (auto& t : threads) t.join();
  progress.Finish();
  summary.ran = static_cast<int>(todo.size());
  summary.failed = failed;
  return summary;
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
