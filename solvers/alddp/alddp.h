#pragma once
// Constrained DDP by augmented Lagrangian (ALTRO style): multipliers and the
// penalty schedule in an outer loop, box-DDP inside for the control bounds.
#include "pneuma/solvers/ddp/augmented_lagrangian.h"
#include "pneuma/solvers/ddp/ddp_core.h"
#include "pneuma/solvers/solver.h"

namespace pneuma {

struct AlSettings {
  double violation_tolerance = 1e-6;  ///< stop when max g <= this (constraint units: MPa, V)
  double rho_init = 10.0;             ///< initial penalty
  double rho_factor = 10.0;           ///< penalty growth when the violation does not drop enough
  double rho_max = 1e12;              ///< beyond this: infeasible (or acceptable, below)
  /// At the penalty limit, a violation at most this is "acceptable", not
  /// "infeasible": the penalty stalls a few times above violation_tolerance on
  /// feasible problems whose constraint is active along a bound (seeded
  /// property test, e.g. chamber-steps with du_max active: 3.7e-6).
  double acceptable_violation = 1e-5;
  double min_violation_decrease = 0.25;  ///< grow rho unless violation <= this * previous
  int max_outer = 40;
};

class AlDdpSolver final : public Solver {
 public:
  explicit AlDdpSolver(SolverSettings s = {}, DdpSettings ds = {}, AlSettings al = {});
  std::string name() const override { return "alddp"; }

 protected:
  void DoSetup(const Problem& p, int max_horizon) override;
  void DoSolve(const Problem& p, const Trajectory* warm_start, SolveResult& r) override;
  std::unique_ptr<Solver> Clone() const override;
  bool SetBackendOption(const std::string& key, const std::string& value) override;
  void DescribeBackendSettings(std::map<std::string, std::string>& out) const override;

 private:
  DdpSettings ddp_;
  AlSettings al_settings_;
  DdpCore core_;
  AugmentedLagrangian al_;
};

std::unique_ptr<Solver> MakeAlDdp();

}  // namespace pneuma
