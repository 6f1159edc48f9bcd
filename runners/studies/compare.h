#pragma once
// The batch solver comparison: run a study's entries (resumable, sharded,
// parallel), then rank the solvers per problem under a stated rule
// (runners/studies/winner.h).
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pneuma/runners/studies/entry_runner.h"
#include "pneuma/runners/studies/study.h"
#include "pneuma/runners/studies/winner.h"

namespace pneuma {

RunSummary RunStudy(const StudySpec& spec, const std::vector<StudyEntry>& entries, const RunOptions& options);

/// The line written for a pair the study does not run: status `skipped`, the
/// reason as `message`, no entry_index (it is no entry) and a key of its own (written once).
nlohmann::json SkippedLine(const StudySpec& spec, const SkippedPair& pair, size_t n_entries);

/// The ranked table: one row per candidate with its fine status
/// (`acceptable` is not `converged`), J, gap to the problem's best ranked J,
/// constraint violation, iterations and timings; the winner marked, an
/// excluded candidate's reason beside it.
std::string FormatTable(const std::vector<Candidate>& cands, const RankRule& rule);

}  // namespace pneuma
