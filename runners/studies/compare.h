#pragma once
// The batch solver comparison: run a study's entries (resumable, sharded,
// parallel), then rank the solvers per problem under a stated rule.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pneuma/runners/studies/entry_runner.h"
#include "pneuma/runners/studies/study.h"

namespace pneuma {

RunSummary RunStudy(const StudySpec& spec, const std::vector<StudyEntry>& entries, const RunOptions& options);

/// Ranking rule: "best-cost" or "realtime:BUDGET_MS".
struct RankRule {
  bool realtime = false;
  double budget_ms = 0;
  std::string text = "best-cost";
  static RankRule Parse(const std::string& text);  ///< throws on a bad rule
};

struct TableRow {
  std::string problem, solver, status;
  double cost = 0;          ///< NaN when failed
  double gap_percent = 0;   ///< to the best converged J of the problem
  int iterations = 0;
  double ms_per_iteration = 0, median_ms = 0, min_ms = 0;
  int repeats = 0;
  bool winner = false;
  nlohmann::json settings;
};

/// One row per (problem, solver) over the lines given (repeats aggregated).
std::vector<TableRow> Summarize(const std::vector<nlohmann::json>& lines, const RankRule& rule);
std::string FormatTable(const std::vector<TableRow>& rows, const RankRule& rule);
/// {rule, winners: {problem: {solver, settings, cost, median_ms}}}.
nlohmann::json WinnerJson(const std::vector<TableRow>& rows, const RankRule& rule);

}  // namespace pneuma
