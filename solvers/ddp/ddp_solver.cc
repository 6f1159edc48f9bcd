#include "pneuma/solvers/ddp/ddp_solver.h"

#include <fmt/format.h>

#include <chrono>

namespace pneuma {

DdpSolver::DdpSolver(std::string name, ControlLimits limits, SolverSettings s, DdpSettings ds)
    : Solver(s), name_(std::move(name)), limits_(limits), ddp_(ds) {}

std::string DdpSolver::DoExplainUnsupported(const Problem& p) const {
  if (!p.constraints.empty())
    return "path constraints are not handled by plain DDP (use alddp or ipopt-ms)";
  return {};
}

void DdpSolver::DoSetup(const Problem& p, int max_horizon) { core_.Setup(p, max_horizon, limits_); }

void DdpSolver::DoSolve(const Problem& p, const Trajectory* warm_start, SolveResult& r) {
  const double t0 = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  core_.Run(p, warm_start, settings_, ddp_, settings_.max_iterations, t0, nullptr, r);
  r.objective = core_.cost();
  xs_are_rollout_ = true;
  objective_is_cost_ = true;  // no penalty terms: the kernel's J sums Stage/Terminal as Evaluate does
}

std::unique_ptr<Solver> DdpSolver::Clone() const {
  return std::make_unique<DdpSolver>(name_, limits_, settings_, ddp_);
}

bool DdpSolver::SetBackendOption(const std::string& key, const std::string& value) {
  if (key == "mu_init") ddp_.mu_init = ParseNumber(key, value);
  else if (key == "mu_min") ddp_.mu_min = ParseNumber(key, value);
  else if (key == "mu_max") ddp_.mu_max = ParseNumber(key, value);
  else if (key == "mu_factor") ddp_.mu_factor = ParseNumber(key, value);
  else if (key == "line_search_steps") ddp_.line_search_steps = ParseInt(key, value);
  else if (key == "min_reduction_ratio") ddp_.min_reduction_ratio = ParseNumber(key, value);
  else return false;
  if (ddp_.line_search_steps < 1) throw std::invalid_argument("setting line_search_steps: expected >= 1");
  if (!(ddp_.mu_factor > 1)) throw std::invalid_argument("setting mu_factor: expected > 1");
  return true;
}

void DdpSolver::DescribeBackendSettings(std::map<std::string, std::string>& out) const {
  out["mu_init"] = fmt::format("{}", ddp_.mu_init);
  out["mu_min"] = fmt::format("{}", ddp_.mu_min);
  out["mu_max"] = fmt::format("{}", ddp_.mu_max);
  out["mu_factor"] = fmt::format("{}", ddp_.mu_factor);
  out["line_search_steps"] = std::to_string(ddp_.line_search_steps);
  out["min_reduction_ratio"] = fmt::format("{}", ddp_.min_reduction_ratio);
}

std::unique_ptr<Solver> MakeIlqg() { return std::make_unique<DdpSolver>("ilqg", ControlLimits::kClampInForwardPass); }
std::unique_ptr<Solver> MakeBoxDdp() { return std::make_unique<DdpSolver>("boxddp", ControlLimits::kBoxQp); }

}  // namespace pneuma
