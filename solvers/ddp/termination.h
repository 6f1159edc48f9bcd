#pragma once
// Where a DDP run stops, decided in one place. Each checkpoint of the
// iteration fills in what it has measured; DecideTermination turns that into
// a status in the precedence of solvers/result.h:
//   non_finite, converged, step_too_small, regularization_limit,
//   max_iterations, time_limit.
// The regularization limit sits with step_too_small, after it: both say the
// iteration can make no more progress, and neither may hide a trajectory that
// already meets a convergence test.
#include "pneuma/solvers/result.h"

namespace pneuma {

/// What one checkpoint of a DDP iteration has measured; a fact it does not
/// measure stays false (nullptr).
struct DdpChecks {
  bool non_finite = false;             ///< the rollout is not finite
  const char* converged = nullptr;     ///< the convergence test that holds (its message), if one does
  bool no_decrease = false;            ///< the line search failed with mu beyond mu_max
  bool regularization_failed = false;  ///< Quu not positive definite within mu_max
  bool iteration_cap = false;          ///< this call's iteration budget is used up
  bool time_up = false;                ///< the solve's wall-clock limit has passed
};

struct DdpStop {
  bool stop = false;
  SolveStatus status = SolveStatus::kMaxIterations;
  const char* message = "";
};

inline DdpStop DecideTermination(const DdpChecks& c) {
  if (c.non_finite) return {true, SolveStatus::kNonFinite, "rollout is not finite"};
  if (c.converged) return {true, SolveStatus::kConverged, c.converged};
  if (c.no_decrease) return {true, SolveStatus::kStepTooSmall, "line search found no decrease"};
  if (c.regularization_failed)
    return {true, SolveStatus::kRegularizationLimit, "Quu not positive definite within the regularization limit"};
  if (c.iteration_cap) return {true, SolveStatus::kMaxIterations, "iteration limit reached"};
  if (c.time_up) return {true, SolveStatus::kTimeLimit, "time limit reached"};
  return {};
}

}  // namespace pneuma
