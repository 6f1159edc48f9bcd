#pragma once
// Winner rules: which configuration of a study won each problem under a
// stated rule, which candidates the rule did not rank and why, and the winner
// file that carries the complete winning configuration for `pneuma mpc
// --solver winner:FILE` (docs/study-to-deployment.md).
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pneuma/problems/problem_config.h"
#include "pneuma/runners/control/deploy_config.h"
#include "pneuma/runners/studies/rank_rule.h"

namespace pneuma {

/// The largest constraint violation a solve may have and still be ranked
/// (a study's `feasibility_tolerance` key overrides it).
inline constexpr double kDefaultFeasibilityTolerance = 1e-6;
/// Scores within this fraction of the best are a tie, and the cheaper
/// configuration wins (open loop: lower median solve time; closed loop: lower
/// compute p99). J is deterministic to ~1e-9 across runs; RMSE of a simulated
/// loop carries the rig's noise, so its tolerance is looser.
inline constexpr double kCostTieFraction = 1e-6;
inline constexpr double kTrackingTieFraction = 1e-3;

/// One configuration of a study: the lines of one (problem, solver, mode,
/// grid point, settings), repeats aggregated.
struct Candidate {
  std::string problem, solver, mode = "open_loop", status, status_detail, description, plant;
  nlohmann::json grid = nlohmann::json::object(), settings = nlohmann::json::object();
  nlohmann::json problem_config, metrics = nlohmann::json::object(), closed_loop;
  double cost = 0, max_violation = 0, median_ms = 0;  ///< open loop (NaN when missing)
  double rmse = 0, compute_p99_ms = 0;                ///< closed loop: median over repeats (NaN when missing)
  std::string rmse_key;                               ///< rmse_kPa or angle_rmse_rad
  int iterations = 0, repeats = 0, deadline_misses = 0;
  bool commands_in_bounds = true;
  bool winner = false;
  std::string excluded;  ///< why the rule did not rank it; empty when ranked
  /// "solver horizon.N=50 cost.alpha_u=0.001": names it in tables and messages.
  std::string Label() const;
};

/// Groups result lines into candidates in first-seen order; a key seen twice counts once.
std::vector<Candidate> GroupCandidates(const std::vector<nlohmann::json>& lines);
/// Marks each problem's winner under `rule` and fills `excluded` of every
/// candidate the rule did not rank.
void ChooseWinners(std::vector<Candidate>& cands, const RankRule& rule, double feasibility_tolerance);
/// The closed-loop candidates of `problem` no other beats on both RMSE and compute p99.
std::vector<const Candidate*> ParetoSet(const std::vector<Candidate>& cands, const std::string& problem);
/// The winner file: {rule, feasibility_tolerance, tie_fraction, study, winners:
/// {problem: {solver, settings, mode, grid, problem_config, metrics, ...}},
/// excluded: {problem: [...]}, pareto: {problem: [...]}}.
nlohmann::json WinnerFileJson(const std::vector<Candidate>& cands, const RankRule& rule, double feasibility_tolerance,
                              const nlohmann::json& study);
/// `<stem of out>.winner.json` in the folder of `out`.
std::string WinnerPathFor(const std::string& out);

/// Adds problem_config and description to a result line, and types its settings.
void CompleteRecord(nlohmann::json& line, const ProblemConfig& config);

}  // namespace pneuma
