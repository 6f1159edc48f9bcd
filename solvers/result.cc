#include "pneuma/solvers/result.h"

namespace pneuma {

const char* StatusName(SolveStatus s) {
  switch (s) {
    case SolveStatus::kConverged: return "converged";
    case SolveStatus::kAcceptable: return "acceptable";
    case SolveStatus::kMaxIterations: return "max_iterations";
    case SolveStatus::kTimeLimit: return "time_limit";
    case SolveStatus::kStepTooSmall: return "step_too_small";
    case SolveStatus::kRegularizationLimit: return "regularization_limit";
    case SolveStatus::kInfeasible: return "infeasible";
    case SolveStatus::kNonFinite: return "non_finite";
    case SolveStatus::kEvaluationFailure: return "evaluation_failure";
    case SolveStatus::kBackendFailure: return "backend_failure";
  }
  return "backend_failure";
}

const char* StatusCategory(SolveStatus s) {
  switch (s) {
    case SolveStatus::kConverged:
    case SolveStatus::kAcceptable: return "converged";
    case SolveStatus::kMaxIterations: return "max_iterations";
    case SolveStatus::kTimeLimit: return "time_limit";
    case SolveStatus::kInfeasible: return "infeasible";
    case SolveStatus::kStepTooSmall:
    case SolveStatus::kRegularizationLimit:
    case SolveStatus::kNonFinite: return "diverged";
    case SolveStatus::kEvaluationFailure:
    case SolveStatus::kBackendFailure: return "error";
  }
  return "error";
}

bool IsSuccess(SolveStatus s) { return s == SolveStatus::kConverged || s == SolveStatus::kAcceptable; }

}  // namespace pneuma
