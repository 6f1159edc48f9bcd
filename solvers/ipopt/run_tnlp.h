#pragma once
// The one way the project runs an Ipopt solve: OptimizeTNLP under the
// process-wide lock, statistics read back under it. Used by the ipopt-ms /
// ipopt-dircol backend and by the identification's least squares.
//
// Debian's Ipopt 3.11 runs sequential MUMPS (with the libmpiseq stub), whose
// Fortran-global state is not thread-safe (Ipopt 3.14 puts the same lock
// around its MUMPS calls): one OptimizeTNLP at a time per process, and an
// application is released under the same lock (ReleaseUnderIpoptLock).
#include <limits>
#include <mutex>

#include "pneuma/solvers/ipopt/ipopt_headers.h"

namespace pneuma::ipopt {

/// The process-wide lock around every MUMPS use.
std::mutex& IpoptMutex();

/// What one OptimizeTNLP returned.
struct TnlpRun {
  Ipopt::ApplicationReturnStatus status = Ipopt::Internal_Error;  ///< NonIpopt_Exception_Thrown on a C++ exception
  bool has_statistics = false;  ///< Ipopt kept statistics (it reached its first iterate)
  int iterations = 0;
  double dual_infeasibility = std::numeric_limits<double>::quiet_NaN();
  double constraint_violation = std::numeric_limits<double>::quiet_NaN();
  double complementarity = 0;
  double kkt_error = 0;
};

/// Runs app.OptimizeTNLP(tnlp) under IpoptMutex(). Never throws for a failed solve.
TnlpRun RunTnlp(Ipopt::IpoptApplication& app, const Ipopt::SmartPtr<Ipopt::TNLP>& tnlp);

/// Drops `app` (and its MUMPS instance) under IpoptMutex().
void ReleaseUnderIpoptLock(Ipopt::SmartPtr<Ipopt::IpoptApplication>& app);

}  // namespace pneuma::ipopt
