#include "pneuma/solvers/ipopt/run_tnlp.h"

#include <exception>

namespace pneuma::ipopt {

std::mutex& IpoptMutex() {
  static std::mutex m;
  return m;
}

TnlpRun RunTnlp(Ipopt::IpoptApplication& app, const Ipopt::SmartPtr<Ipopt::TNLP>& tnlp) {
  TnlpRun run;
  std::lock_guard<std::mutex> lock(IpoptMutex());
  try {
    run.status = app.OptimizeTNLP(tnlp);
  } catch (const std::exception&) {
    run.status = Ipopt::NonIpopt_Exception_Thrown;
  }
  Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app.Statistics();
  if (Ipopt::IsValid(stats)) {
    run.has_statistics = true;
    run.iterations = stats->IterationCount();
    stats->Infeasibilities(run.dual_infeasibility, run.constraint_violation, run.complementarity, run.kkt_error);
  }
  return run;
}

void ReleaseUnderIpoptLock(Ipopt::SmartPtr<Ipopt::IpoptApplication>& app) {
  std::lock_guard<std::mutex> lock(IpoptMutex());
  app = nullptr;
}

}  // namespace pneuma::ipopt
