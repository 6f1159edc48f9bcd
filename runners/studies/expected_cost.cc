#include "pneuma/runners/studies/expected_cost.h"

#include <algorithm>
#include <cmath>

namespace pneuma {
namespace {

// Measured ratios (docs/performance.md, `pneuma bench`), rounded: the
// Ipopt backends take ~200x a box-DDP solve of the same chamber problem; a
// CVODES step ~20x an RK4 substep; a warm-started MPC update ~1/10 of a
// cold solve (1.1 iterations against ~13).
constexpr double kIpoptFactor = 200.0;
constexpr double kCvodesStepFactor = 20.0;
constexpr double kWarmUpdateFraction = 0.1;

int Actuators(const ProblemConfig& c) {
  if (c.hand) return std::max(1, c.hand_config.n_act);
  return c.model == ModelKind::kJoint ? 2 : 1;
}

double StepCost(const ProblemConfig& c) {
  if (c.model == ModelKind::kThinPlate)
    return c.integrator.kind == Integrator::kCvodes ? kCvodesStepFactor : std::max(1, c.integrator.substeps);
  if (c.model == ModelKind::kJoint) return std::max(1, c.joint_substeps);
  return 1.0;
}

bool IsIpopt(const std::string& solver) { return solver.rfind("ipopt", 0) == 0; }

}  // namespace

double ExpectedSolveCost(const ProblemConfig& c, const std::string& solver) {
  const double a = Actuators(c);
  if (solver == "pidf") return 1e-3 * a;  // a feedback law: no optimisation
  // DDP-family work per iteration is linear in N and (block-diagonal) in the
  // actuators; a sparse interior-point iteration grows a little faster.
  const double per_stage = StepCost(c) * (IsIpopt(solver) ? kIpoptFactor * std::pow(a, 1.2) : a);
  return std::max(1, c.N) * per_stage;
}

double ExpectedClosedLoopCost(const ProblemConfig& c, const std::string& solver, double duration_s) {
  const double plans = c.dt > 0 ? std::max(1.0, duration_s / c.dt) : 1.0;
  return plans * kWarmUpdateFraction * ExpectedSolveCost(c, solver);
}

}  // namespace pneuma
