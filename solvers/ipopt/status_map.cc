#include "pneuma/solvers/ipopt/status_map.h"

#include "pneuma/solvers/ipopt/ipopt_headers.h"

namespace pneuma::ipopt {

MappedStatus MapIpoptStatus(int app_status, const StatusContext& c) {
  using S = SolveStatus;
  switch (static_cast<Ipopt::ApplicationReturnStatus>(app_status)) {
    case Ipopt::Solve_Succeeded: return {S::kConverged, "Ipopt: optimal solution found"};
    case Ipopt::Solved_To_Acceptable_Level: return {S::kAcceptable, "Ipopt: solved to acceptable level"};
    case Ipopt::Feasible_Point_Found: return {S::kAcceptable, "Ipopt: feasible point found (square problem)"};
    case Ipopt::Infeasible_Problem_Detected: return {S::kInfeasible, "Ipopt: converged to a point of local infeasibility"};
    case Ipopt::Search_Direction_Becomes_Too_Small: return {S::kStepTooSmall, "Ipopt: search direction too small"};
    case Ipopt::Diverging_Iterates: return {S::kNonFinite, "Ipopt: iterates diverging"};
    case Ipopt::User_Requested_Stop:
      if (c.stopped_for_time) return {S::kTimeLimit, "wall-clock limit reached"};
      return {S::kBackendFailure, "Ipopt: user requested stop"};
    case Ipopt::Maximum_Iterations_Exceeded: return {S::kMaxIterations, "Ipopt: maximum iterations exceeded"};
    case Ipopt::Maximum_CpuTime_Exceeded: return {S::kTimeLimit, "Ipopt: maximum CPU time exceeded"};
    case Ipopt::Restoration_Failed:
      if (c.saw_non_finite) return {S::kNonFinite, "Ipopt: restoration failed after non-finite model values"};
      if (c.primal_infeasible) return {S::kInfeasible, "Ipopt: restoration failed, constraints still violated"};
      return {S::kBackendFailure, "Ipopt: restoration failed at a feasible point"};
    case Ipopt::Error_In_Step_Computation:
      if (c.saw_non_finite) return {S::kNonFinite, "Ipopt: error in step computation after non-finite model values"};
      return {S::kBackendFailure, "Ipopt: error in step computation"};
    case Ipopt::Invalid_Number_Detected: return {S::kNonFinite, "Ipopt: invalid number in a model evaluation"};
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return {S::kBackendFailure, "Ipopt: not enough degrees of freedom"};
    case Ipopt::Invalid_Problem_Definition: return {S::kBackendFailure, "Ipopt: invalid problem definition"};
    case Ipopt::Invalid_Option: return {S::kBackendFailure, "Ipopt: invalid option"};
    case Ipopt::Unrecoverable_Exception: return {S::kBackendFailure, "Ipopt: unrecoverable exception"};
    case Ipopt::NonIpopt_Exception_Thrown:
      if (c.saw_exception) return {S::kEvaluationFailure, "a model evaluation threw"};
      return {S::kBackendFailure, "Ipopt: non-Ipopt exception thrown"};
    case Ipopt::Insufficient_Memory: return {S::kBackendFailure, "Ipopt: insufficient memory"};
    case Ipopt::Internal_Error: return {S::kBackendFailure, "Ipopt: internal error"};
  }
  return {S::kBackendFailure, "Ipopt: unknown return status"};
}

const char* IpoptStatusName(int app_status) {
  switch (static_cast<Ipopt::ApplicationReturnStatus>(app_status)) {
    case Ipopt::Solve_Succeeded: return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates: return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop: return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found: return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed: return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option: return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected: return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception: return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory: return "Insufficient_Memory";
    case Ipopt::Internal_Error: return "Internal_Error";
  }
  return "Unknown";
}

}  // namespace pneuma::ipopt
