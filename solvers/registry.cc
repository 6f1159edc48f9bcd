#include "pneuma/solvers/registry.h"

#include <fmt/format.h>

#include <stdexcept>

#include "pneuma/solvers/alddp/alddp.h"
#include "pneuma/solvers/ddp/ddp_solver.h"
#include "pneuma/solvers/ipopt/ipopt_solvers.h"

namespace pneuma {

const std::vector<SolverEntry>& SolverRegistry() {
  static const std::vector<SolverEntry> table = {
      {"ilqg", "iterative LQG (Tassa, Erez & Todorov 2012): Gauss-Newton DDP, adaptive LM regularization",
       "bounds: clamped in the forward pass only (baseline, not optimal at active bounds); no path constraints",
       MakeIlqg},
      {"boxddp", "control-limited DDP (Tassa, Mansard & Todorov 2014): projected-Newton box QP on Quu",
       "bounds: exact; no path constraints", MakeBoxDdp},
      {"alddp", "augmented-Lagrangian constrained DDP (ALTRO style) around box-DDP",
       "bounds: exact; path constraints g(x,u) <= 0 (p_max, du_max)", MakeAlDdp},
      {"ipopt-ms", "multiple shooting on F through Ipopt (exact sparse Hessian or L-BFGS, MUMPS)",
       "bounds and path constraints native; warm start", MakeIpoptMultipleShooting, IpoptAvailable()},
      {"ipopt-dircol", "direct collocation (trapezoidal or Hermite-Simpson) on the continuous dynamics via Ipopt",
       "bounds and path constraints at nodes; models with a continuous form", MakeIpoptCollocation,
       IpoptAvailable()},
  };
  return table;
}

std::vector<std::string> SolverNames() {
  std::vector<std::string> names;
  for (const auto& e : SolverRegistry())
    if (e.available) names.push_back(e.name);
  return names;
}

std::unique_ptr<Solver> MakeSolver(const std::string& name) {
  for (const auto& e : SolverRegistry())
    if (e.name == name && e.available) return e.make();
  std::string valid;
  for (const auto& n : SolverNames()) valid += (valid.empty() ? "" : ", ") + n;
  throw std::invalid_argument(fmt::format("unknown solver '{}'; valid solvers: {}", name, valid));
}

}  // namespace pneuma
