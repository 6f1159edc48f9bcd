#pragma once
// Result lines (docs/solvers.md, "The result line"): one JSON object per solve, one
// line each in a .jsonl file.
#include <nlohmann/json.hpp>
#include <string>

#include "pneuma/problems/ocp.h"
#include "pneuma/runners/control/closed_loop.h"
#include "pneuma/solvers/result.h"
#include "pneuma/solvers/solver.h"

namespace pneuma {

/// The JSON object of one solve: solver, problem, status, cost, iterations,
/// timings, trace and the trajectories u, p (kPa) and pdes (kPa).
nlohmann::json ResultToJson(const Problem& p, const Solver& solver, const SolveResult& r);
/// A closed-loop run's fields: `metrics` (units in the names; the joint's
/// angle errors in rad, else pressure errors in kPa), the per-tick traces t [s],
/// p, pdes [kPa], u [V] (and theta, theta_des [rad] per joint) kept every
/// `trace_every`-th tick so a line stays below about kTraceBudgetBytes, and
/// the policy-timing histogram of every plan (`compute_ms_histogram`), and
/// `settle_s` (the metrics skip the ticks before it).
nlohmann::json ClosedLoopToJson(const ClosedLoopMetrics& m, const ClosedLoopTrace& tr, bool joint, double settle_s);
/// What the traces of one closed-loop line may take, roughly.
constexpr double kTraceBudgetBytes = 150e3;
/// The thinning step: 1 when every tick fits the budget.
int TraceEvery(size_t ticks, size_t channels);

/// The line written when a solve could not even start (bad setup etc.).
nlohmann::json FailedResultJson(const std::string& problem, const std::string& solver, const std::string& reason);

/// Appends one line and flushes it in a single write, so a killed run leaves
/// at worst one torn last line. Throws std::runtime_error naming the file.
void AppendJsonLine(const std::string& path, const nlohmann::json& line);

/// Call before appending to a file a killed run may have left: when its last
/// line has no newline (a torn write), that fragment is cut off, so the next
/// appended line does not fuse with it into one more unreadable line (which
/// would lose that entry too). A last line that is a whole JSON object and
/// only lacks its newline gets the newline instead. Returns what was done
/// ("" when the file was missing or ended cleanly). Throws naming the file.
std::string RepairTornTail(const std::string& path);

}  // namespace pneuma
