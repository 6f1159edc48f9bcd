#pragma once
// What a solve reports: a status (never an exception), the cost J through F,
// iteration trace, trajectories and gains.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "pneuma/problems/ocp.h"
#include "pneuma/solvers/gains.h"

namespace pneuma {

/// How a solve ended. Precedence when several hold at once, checked in this
/// order by every backend: non_finite, converged/acceptable, step_too_small
/// and regularization_limit, max_iterations, time_limit.
enum class SolveStatus {
  kConverged,            ///< met the tolerances
  kAcceptable,           ///< met the looser "acceptable" tolerances (Ipopt)
  kMaxIterations,
  kTimeLimit,
  kStepTooSmall,         ///< line search found no decrease
  kRegularizationLimit,  ///< Quu could not be made positive definite
  kInfeasible,           ///< constraints cannot be met
  kNonFinite,            ///< NaN/inf in dynamics, cost or iterates
  kEvaluationFailure,    ///< a model evaluation failed (integrator error)
  kBackendFailure,       ///< the backend itself failed (setup, licence, internal error)
};

/// Fine-grained name, e.g. "regularization_limit".
const char* StatusName(SolveStatus s);
/// The spec's coarse JSON category: converged | max_iterations | time_limit |
/// infeasible | diverged | error.
const char* StatusCategory(SolveStatus s);
bool IsSuccess(SolveStatus s);

/// One row of the per-iteration trace.
struct IterationRecord {
  int iteration = 0;
  double cost = 0;                ///< J after the iteration
  double expected_reduction = 0;  ///< model-predicted decrease of the accepted step
  double actual_reduction = 0;
  double step = 0;                ///< line-search step length (alpha)
  double regularization = 0;      ///< mu (DDP) or log10(mu) barrier (Ipopt)
  double max_violation = 0;       ///< bounds and constraints
  double wall_time_s = 0;         ///< since the start of the solve
};

struct SolveTimings {
  double setup_s = 0;
  double solve_s = 0;
  double model_s = 0;          ///< dynamics and cost derivatives
  double linear_algebra_s = 0; ///< backward pass / KKT solves
};

struct SolveResult {
  SolveStatus status = SolveStatus::kBackendFailure;
  const char* message = "";   ///< static text: why it stopped (no allocation)
  double cost = 0;            ///< J of spec section 1, re-evaluated through F
  double objective = 0;       ///< the backend's own objective (e.g. dircol's transcribed one)
  int iterations = 0;
  double primal_infeasibility = 0;
  double dual_infeasibility = 0;
  double max_constraint_violation = 0;
  SolveTimings timings;
  std::vector<IterationRecord> trace;   ///< reserved at Setup
  Trajectory traj;                      ///< xs rolled out through F from the returned us
  Gains K;                              ///< feedback gains (nu x nx) per stage, if has_gains
  bool has_gains = false;
  int native_status = 0;                ///< backend-native code (Ipopt's ApplicationReturnStatus)
  std::string native_name;              ///< its name
};

}  // namespace pneuma
