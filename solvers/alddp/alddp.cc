#include "pneuma/solvers/alddp/alddp.h"

#include <fmt/format.h>

#include <chrono>

namespace pneuma {

AlDdpSolver::AlDdpSolver(SolverSettings s, DdpSettings ds, AlSettings al) : Solver(s), ddp_(ds), al_settings_(al) {}

void AlDdpSolver::DoSetup(const Problem& p, int max_horizon) {
  core_.Setup(p, max_horizon, ControlLimits::kBoxQp);
  al_.Setup(p, max_horizon);
}

void AlDdpSolver::DoSolve(const Problem& p, const Trajectory* warm_start, SolveResult& r) {
  const double t0 = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  xs_are_rollout_ = true;
  if (p.constraints.empty()) {  // plain box-DDP
    core_.Run(p, warm_start, settings_, ddp_, settings_.max_iterations, t0, nullptr, r);
    r.objective = core_.cost();
    return;
  }
  al_.Reset(al_settings_.rho_init);
  const Trajectory* start = warm_start;
  double previous_violation = std::numeric_limits<double>::infinity();
  r.status = SolveStatus::kMaxIterations;
  for (int outer = 0; outer < al_settings_.max_outer; ++outer) {
    const int budget = settings_.max_iterations - r.iterations;
    if (budget <= 0) break;
    SolveResult& inner = r;  // the core appends its trace and iterations to r
    core_.Run(p, start, settings_, ddp_, budget, t0, &al_, inner);
    start = &r.traj;
    const double violation = al_.MaxViolation(p, r.traj);
    r.primal_infeasibility = violation;
    if (r.status == SolveStatus::kNonFinite || r.status == SolveStatus::kRegularizationLimit ||
        r.status == SolveStatus::kTimeLimit)
      break;
    const bool inner_converged = r.status == SolveStatus::kConverged;
    if (violation <= al_settings_.violation_tolerance && inner_converged) {
      r.status = SolveStatus::kConverged;
      r.message = "constraints within tolerance and inner problem converged";
      break;
    }
    al_.UpdateMultipliers(p, r.traj);
    if (violation > al_settings_.min_violation_decrease * previous_violation) {
      if (al_.rho() * al_settings_.rho_factor > al_settings_.rho_max) {
        if (violation <= al_settings_.acceptable_violation && inner_converged) {
          r.status = SolveStatus::kAcceptable;
          r.message = "penalty limit reached with the constraint violation above violation_tolerance "
                      "but within acceptable_violation";
        } else {
          r.status = SolveStatus::kInfeasible;
          r.message = "penalty limit reached with the constraint violation above acceptable_violation";
        }
        break;
      }
      al_.set_rho(al_.rho() * al_settings_.rho_factor);
    }
    previous_violation = violation;
    r.status = SolveStatus::kMaxIterations;
    r.message = "outer iteration limit reached";
  }
  r.objective = core_.cost();
}

std::unique_ptr<Solver> AlDdpSolver::Clone() const { return std::make_unique<AlDdpSolver>(settings_, ddp_, al_settings_); }

bool AlDdpSolver::SetBackendOption(const std::string& key, const std::string& value) {
  if (key == "violation_tolerance") al_settings_.violation_tolerance = ParseNumber(key, value);
  else if (key == "rho_init") al_settings_.rho_init = ParseNumber(key, value);
  else if (key == "rho_factor") al_settings_.rho_factor = ParseNumber(key, value);
  else if (key == "rho_max") al_settings_.rho_max = ParseNumber(key, value);
  else if (key == "max_outer") al_settings_.max_outer = ParseInt(key, value);
  else if (key == "acceptable_violation") al_settings_.acceptable_violation = ParseNumber(key, value);
  else if (key == "mu_init") ddp_.mu_init = ParseNumber(key, value);
  else return false;
  return true;
}

void AlDdpSolver::DescribeBackendSettings(std::map<std::string, std::string>& out) const {
  out["violation_tolerance"] = fmt::format("{}", al_settings_.violation_tolerance);
  out["rho_init"] = fmt::format("{}", al_settings_.rho_init);
  out["rho_factor"] = fmt::format("{}", al_settings_.rho_factor);
  out["rho_max"] = fmt::format("{}", al_settings_.rho_max);
  out["max_outer"] = std::to_string(al_settings_.max_outer);
  out["acceptable_violation"] = fmt::format("{}", al_settings_.acceptable_violation);
  out["mu_init"] = fmt::format("{}", ddp_.mu_init);
}

std::unique_ptr<Solver> MakeAlDdp() { return std::make_unique<AlDdpSolver>(); }

}  // namespace pneuma
