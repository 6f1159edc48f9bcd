#pragma once
// What `pneuma mpc --solver winner:FILE` runs: the winner file of a study
// (runners/studies/winner.h) resolved into the problem, the solver with its
// settings and the planner's settings, or a clear refusal when the winner
// cannot apply to this run. docs/study-to-deployment.md walks through it.
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pneuma/problems/problem_config.h"
#include "pneuma/runners/control/mpc_controller.h"

namespace pneuma {

/// The resolved problem as a JSON object with the problem file's keys (result
/// lines' `problem_config`): its dump is YAML that ProblemConfigFromJson reads
/// back to the same problem.
nlohmann::json ProblemConfigJson(const ProblemConfig& config);
/// The inverse; `origin` names it in messages. Throws ProblemFileError.
ProblemConfig ProblemConfigFromJson(const nlohmann::json& j, const std::string& origin);
/// Settings as typed values: numbers and booleans parsed, other text kept.
nlohmann::json TypedSettings(const std::map<std::string, std::string>& settings);

/// The problem with `keys` (dotted problem-file keys, values as YAML text)
/// applied through the problem-file reader, so each key is validated exactly
/// as in a file. A sweep builds its grid points with it, a deployment its winner.
ProblemConfig ApplyProblemOverrides(const ProblemConfig& base,
                                    const std::vector<std::pair<std::string, std::string>>& keys,
                                    const std::string& origin);

/// The planner settings a closed-loop study gives a solver: its max_iterations
/// per update when below 200 (the offline default), else MpcSettings' 10; its
/// tolerance when it is not the offline default 1e-9, else MpcSettings'.
void PlannerSettingsFromSolver(const SolverSettings& solver, MpcSettings& ms);

struct DeployConfig {
  ProblemConfig problem;
  std::string solver;
  /// Solver settings in the winner file, applied with Solver::Set (the
  /// planner's max_iterations and tolerance are not: MpcSettings carries them).
  std::vector<std::pair<std::string, std::string>> settings;
  int iterations = MpcSettings{}.iterations;
  double tolerance = MpcSettings{}.tolerance;
  nlohmann::json source;  ///< file, rule, study, mode, grid, plant, metrics of the winner
};

/// Reads winner file `path` and picks the winner of `given`'s problem (or,
/// with no problem given, the file's only winner). With a problem given, the
/// winner's grid keys are applied to it; without one, the winner's own
/// resolved problem runs. Throws std::invalid_argument naming the file when
/// the winner cannot apply: no winner for the problem, several winners and no
/// problem given, a dt other than the run's tick `tick_s`, a closed-loop
/// winner found on the planning model only, a file without the complete
/// configuration.
DeployConfig ResolveWinnerFile(const std::string& path, const std::optional<ProblemConfig>& given, double tick_s);

/// What runs, for `pneuma mpc --print-config` and the summary: solver,
/// settings, planner settings, N, dt, cost weights, model and its source.
nlohmann::json DeployConfigJson(const ProblemConfig& problem, const std::string& solver,
                                const nlohmann::json& settings, const MpcSettings& ms, const nlohmann::json& source);

}  // namespace pneuma
