#pragma once
// The batch solver comparison: run a study's entries (resumable, sharded,
// parallel), then rank the solvers per problem under a stated rule.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "runners/study.h"

namespace pneuma {

struct RunOptions {
  std::string out = "results.jsonl";  ///< appended; entries already in it are skipped
  int jobs = 1;                       ///< parallel entries (threads)
  int shard_index = 0, shard_count = 1;
  bool progress = true;
};

struct RunSummary {
  int total = 0;       ///< entries of this shard
  int already = 0;     ///< found in the output file and skipped
  int ran = 0;
  int failed = 0;      ///< ran but did not converge, or could not start
  std::vector<std::string> warnings;
};

/// Parses "I/N" (0 <= I < N). Throws with a clear message.
void ParseShard(const std::string& text, int& index, int& count);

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
