// Where the DDP backends stop: the documented precedence of the statuses,
// the default tolerance's accuracy on the part of J the controls can change,
// and AL-DDP's honest trace and status on constrained problems.
#include <gtest/gtest.h>

#include <cmath>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/solvers/ddp/termination.h"
#include "pneuma/solvers/registry.h"
#include "tests/solvers/lq_problem.h"

namespace pneuma {
namespace {

const char* kDdpBackends[] = {"ilqg", "boxddp", "alddp"};

TEST(DdpTermination, DecisionFollowsTheDocumentedPrecedence) {
  DdpChecks all;
  all.non_finite = true;
  all.converged = "test";
  all.no_decrease = all.regularization_failed = all.iteration_cap = all.time_up = true;
  EXPECT_EQ(DecideTermination(all).status, SolveStatus::kNonFinite);
  all.non_finite = false;
  EXPECT_EQ(DecideTermination(all).status, SolveStatus::kConverged);
  EXPECT_STREQ(DecideTermination(all).message, "test");
  all.converged = nullptr;
  EXPECT_EQ(DecideTermination(all).status, SolveStatus::kStepTooSmall);
  all.no_decrease = false;
  EXPECT_EQ(DecideTermination(all).status, SolveStatus::kRegularizationLimit);
  all.regularization_failed = false;
  EXPECT_EQ(DecideTermination(all).status, SolveStatus::kMaxIterations);
  all.iteration_cap = false;
  EXPECT_EQ(DecideTermination(all).status, SolveStatus::kTimeLimit);
  all.time_up = false;
  EXPECT_FALSE(DecideTermination(all).stop);
}

// x' = x (the control moves nothing), l = x^2 - u^2: Quu = -2 whatever mu
// (state-space regularization adds mu B'B = 0), so no backward pass succeeds.
class InertDynamics final : public Dynamics {
 public:
  int nx() const override { return 1; }
  int nu() const override { return 1; }
  void Step(const StageView&, ConstVec x, ConstVec, Vec xn, DynamicsData&) const override { xn = x; }
  void StepDiff(const StageView&, ConstVec x, ConstVec, Vec xn, Mat fx, Mat fu, DynamicsData&) const override {
    xn = x;
    fx(0, 0) = 1;
    fu(0, 0) = 0;
  }
};

class ConcaveInUCost final : public Cost {
 public:
  double Stage(const StageView&, ConstVec x, ConstVec u) const override { return x[0] * x[0] - u[0] * u[0]; }
  double StageDiff(const StageView&, ConstVec x, ConstVec u, Vec lx, Vec lu, Mat lxx, Mat lux,
                   Mat luu) const override {
    lx[0] = 2 * x[0];
    lu[0] = -2 * u[0];
    lxx(0, 0) = 2;
    lux(0, 0) = 0;
    luu(0, 0) = -2;
    return Stage({}, x, u);
  }
  double Terminal(const StageView&, ConstVec x) const override { return x[0] * x[0]; }
  double TerminalDiff(const StageView&, ConstVec x, Vec lx, Mat lxx) const override {
    lx[0] = 2 * x[0];
    lxx(0, 0) = 2;
    return x[0] * x[0];
  }
};

// Convergence outranks the regularization limit: at u = u_max every control
// is pressed against its bound by the gradient (a strict local minimum), so
// ilqg, whose backward pass fails there, must still end converged; with the
// limit tested first it ended regularization_limit. From u = 0 (a maximum)
// the limit is the honest answer.
TEST(DdpTermination, ConvergenceOutranksTheRegularizationLimit) {
  auto lq = testing::MakeLqProblem(1, 1, 10, 3, /*bound=*/1.0);
  Problem p = lq.problem;
  p.dynamics = std::make_shared<InertDynamics>();
  p.cost = std::make_shared<ConcaveInUCost>();
  auto s = MakeSolver("ilqg");
  s->Setup(p);
  EXPECT_EQ(s->Solve(p).status, SolveStatus::kRegularizationLimit);
  Trajectory at_bound;
  at_bound.Resize(p.N, 1, 1);
  for (auto& u : at_bound.us) u[0] = 1.0;
  const SolveResult& r = s->Solve(p, &at_bound);
  EXPECT_EQ(r.status, SolveStatus::kConverged) << r.message;
  EXPECT_EQ(r.iterations, 0);
}

// J of the first stage at the solution: x0 fixes its state part, so it is
// the part of J no solver can change (counting u0's part in too makes the
// accuracy test below stricter, not looser).
double FirstStage(const Problem& p, const Trajectory& t) { return p.cost->Stage(p.View(0), t.xs[0], t.us[0]); }

// Each backend's default against itself run to 1e-14: the gap on J minus its
// first stage is at most 1e-9 of it.
void ExpectDefaultAccurate(const ProblemConfig& c, double min_first_share) {
  const Problem p = BuildProblem(c);
  for (const char* name : kDdpBackends) {
    SCOPED_TRACE(c.name + " " + name);
    auto def = MakeSolver(name), tight = MakeSolver(name);
    tight->Set("tolerance", "1e-14");
    tight->Set("gradient_tolerance", "1e-14");
    tight->Set("max_iterations", "2000");
    def->Setup(p);
    tight->Setup(p);
    const SolveResult& r = def->Solve(p);
    const SolveResult& ref = tight->Solve(p);
    ASSERT_EQ(r.status, SolveStatus::kConverged) << r.message;
    const double first = FirstStage(p, ref.traj);
    ASSERT_GT(first, min_first_share * ref.cost) << "test premise: the first stage is most of J";
    const double reducible = ref.cost - first;
    EXPECT_LE(r.cost - ref.cost, 1e-9 * reducible) << "gap " << (r.cost - ref.cost) / reducible;
    EXPECT_GE(r.cost - ref.cost, -1e-12 * ref.cost) << "the reference must be the tighter solve";
  }
}

TEST(DdpAccuracy, DefaultReachesTheReducibleToleranceOnChamberSine) {
  ProblemConfig c = ShippedProblemConfig("chamber-sine");
  ExpectDefaultAccurate(c, 0.5);
}

TEST(DdpAccuracy, DefaultReachesTheReducibleToleranceWhenTheFirstNodeDominates) {
  ProblemConfig c = ShippedProblemConfig("chamber-sine");
  c.name = "chamber-sine-x0-far";
  c.x0_p_kPa = 600;  // the reference starts at 350 kPa
  ExpectDefaultAccurate(c, 0.9);
}

ProblemConfig Constrained() {
  ProblemConfig c = ShippedProblemConfig("chamber-sine");
  c.constraints.has_p_max = true;
  c.constraints.p_max_kPa = 480;
  c.constraints.has_du_max = true;
  c.constraints.du_max = 0.2;
  return c;
}

// Every trace row is an iterate as the result would report it: J without the
// penalty terms and the true violation. The last row is the returned
// trajectory, so it agrees with the result exactly.
TEST(AlDdpHonesty, TraceReportsTrueJAndViolation) {
  const Problem p = BuildProblem(Constrained());
  auto s = MakeSolver("alddp");
  s->Setup(p);
  const SolveResult& r = s->Solve(p);
  ASSERT_FALSE(r.trace.empty());
  double worst_row = 0;
  for (const auto& row : r.trace) worst_row = std::max(worst_row, row.max_violation);
  EXPECT_GT(worst_row, 1e-3) << "the early (low-penalty) iterates violate p_max";
  EXPECT_NEAR(r.trace.back().cost, r.cost, 1e-12 * std::abs(r.cost));
  EXPECT_NEAR(r.trace.back().max_violation, r.max_constraint_violation, 1e-12);
  if (r.status == SolveStatus::kConverged) {
    EXPECT_LE(r.max_constraint_violation, 1e-6);
  }
}

// A solve that ends above the violation tolerance is never converged: with
// the penalty held at 1 the violation stalls far above 1e-9, so it ends
// acceptable (within a loose acceptable_violation) or infeasible.
TEST(AlDdpHonesty, ViolationAboveToleranceIsNotConverged) {
  const Problem p = BuildProblem(Constrained());
  for (const char* acceptable : {"1", "1e-12"}) {
    SCOPED_TRACE(acceptable);
    auto s = MakeSolver("alddp");
    s->Set("violation_tolerance", "1e-9");
    s->Set("acceptable_violation", acceptable);
    s->Set("rho_init", "1");
    s->Set("rho_max", "1");
    s->Setup(p);
    const SolveResult& r = s->Solve(p);
    ASSERT_GT(r.max_constraint_violation, 1e-9) << "test premise: the capped penalty leaves a violation";
    EXPECT_NE(r.status, SolveStatus::kConverged) << r.message;
    EXPECT_EQ(r.status, std::string(acceptable) == "1" ? SolveStatus::kAcceptable : SolveStatus::kInfeasible)
        << r.message;
    EXPECT_NE(std::string(r.message).find("violation"), std::string::npos) << r.message;
  }
}

}  // namespace
}  // namespace pneuma
