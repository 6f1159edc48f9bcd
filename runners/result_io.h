#pragma once
// Result lines (spec problems.md section 6): one JSON object per solve, one
// line each in a .jsonl file.
#include <nlohmann/json.hpp>
#include <string>

#include "problems/ocp.h"
#include "solvers/result.h"
#include "solvers/solver.h"

namespace pneuma {

/// The JSON object of one solve: solver, problem, status, cost, iterations,
/// timings, trace and the trajectories u, p (kPa) and pdes (kPa).
nlohmann::json ResultToJson(const Problem& p, const Solver& solver, const SolveResult& r);
/// The line written when a solve could not even start (bad setup etc.).
nlohmann::json FailedResultJson(const std::string& problem, const std::string& solver, const std::string& reason);

/// Appends one line and flushes it in a single write, so a killed run leaves
/// at worst one torn last line. Throws std::runtime_error naming the file.
void AppendJsonLine(const std::string& path, const nlohmann::json& line);

}  // namespace pneuma
