#pragma once
// Ipopt's ApplicationReturnStatus -> SolveStatus, in one table.
#include "pneuma/solvers/result.h"

namespace pneuma::ipopt {

/// What the backend knew when Ipopt returned, to split ambiguous codes.
struct StatusContext {
  bool primal_infeasible = false;  ///< final constraint violation above constr_viol_tol
  bool stopped_for_time = false;   ///< our intermediate callback stopped on the wall-clock limit
  bool saw_non_finite = false;     ///< a model evaluation returned NaN/inf (and we returned false)
  bool saw_exception = false;      ///< a model evaluation threw (and we returned false)
};

struct MappedStatus {
  SolveStatus status;
  const char* message;  ///< static text
};

/// Maps an Ipopt::ApplicationReturnStatus value.
MappedStatus MapIpoptStatus(int app_status, const StatusContext& context);
/// Ipopt's enumerator name, e.g. "Solve_Succeeded".
const char* IpoptStatusName(int app_status);

}  // namespace pneuma::ipopt
