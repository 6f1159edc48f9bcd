// The DDP backends (ilqg, boxddp, alddp) against the LQ oracle, each other,
// their bounds, warm starts and failure modes.
#include <gtest/gtest.h>

#include <cmath>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/solvers/registry.h"
#include "tests/solvers/lq_problem.h"

namespace pneuma {
namespace {

const char* kDdpBackends[] = {"ilqg", "boxddp", "alddp"};

double MaxControlError(const Trajectory& t, const std::vector<Eigen::VectorXd>& us) {
  double e = 0;
  for (size_t k = 0; k < us.size(); ++k) e = std::max(e, (t.us[k] - us[k]).lpNorm<Eigen::Infinity>());
  return e;
}

TEST(Ddp, LqOracleOneIteration) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const auto lq = testing::MakeLqProblem(4, 2, 30, seed);
    const auto us = testing::RiccatiControls(lq.A, lq.B, lq.Q, lq.R, lq.Qf, lq.problem.x0, lq.problem.N);
    for (const char* name : kDdpBackends) {
      auto solver = MakeSolver(name);
      solver->Setup(lq.problem);
      const SolveResult& r = solver->Solve(lq.problem);
      EXPECT_EQ(r.status, SolveStatus::kConverged) << name << " " << r.message;
      EXPECT_EQ(r.iterations, 1) << name;
      EXPECT_LT(MaxControlError(r.traj, us), 1e-9) << name << " seed " << seed;
    }
  }
}

ProblemConfig Config(const std::string& name, Penalty penalty) {
  ProblemConfig c = ShippedProblemConfig(name);
  c.cost.penalty = penalty;
  return c;
}

TEST(Ddp, BoxDdpAndAlDdpAgreeWithoutConstraints) {
  for (const char* name : {"chamber-sine", "chamber-steps", "chamber-random"}) {
    for (Penalty pen : {Penalty::kQuadratic, Penalty::kSmoothAbs}) {
      const Problem p = BuildProblem(Config(name, pen));
      auto box = MakeSolver("boxddp"), al = MakeSolver("alddp");
      box->Setup(p);
      al->Setup(p);
      const SolveResult& rb = box->Solve(p);
      const SolveResult& ra = al->Solve(p);
      ASSERT_TRUE(IsSuccess(rb.status)) << name << " " << rb.message;
      ASSERT_TRUE(IsSuccess(ra.status)) << name << " " << ra.message;
      EXPECT_NEAR(rb.cost, ra.cost, 1e-6 * std::abs(rb.cost)) << name;
    }
  }
}

// The reported J is the kernel's own sum (Finish does not re-evaluate it for
// ilqg/boxddp): it must be exactly what Problem::Evaluate gives for the
// returned trajectory, cold, warm and at the iteration cap.
TEST(Ddp, ReportedCostIsExactlyTheEvaluatedCost) {
  for (const auto& sp : ShippedProblems()) {
    for (const char* name : {"ilqg", "boxddp"}) {
      SCOPED_TRACE(sp.name + " " + name);
      const Problem p = BuildProblem(ShippedProblemConfig(sp.name));
      auto solver = MakeSolver(name);
      solver->Setup(p);
      // Blocks: the sum of the blocks' J, in another order than the stacked sum.
      const double tol = p.separable() ? 1e-13 : 0.0;
      auto expect_cost = [&](const SolveResult& r) {
        const double J = p.Evaluate(r.traj);
        EXPECT_NEAR(r.cost, J, tol * std::abs(J));
      };
      const SolveResult cold = solver->Solve(p);
      expect_cost(cold);
      const SolveResult warm = solver->Solve(p, &cold.traj);
      expect_cost(warm);
      solver->Set("max_iterations", "1");
      expect_cost(solver->Solve(p));
    }
  }
}

TEST(Ddp, IlqgMatchesBoxDdpWhereNoBoundIsActive) {
  // With bounds far away the forward-pass clamp never acts: same optimum.
  ProblemConfig c = Config("chamber-sine", Penalty::kQuadratic);
  c.u_min = -5;
  c.u_max = 5;
  const Problem p = BuildProblem(c);
  auto il = MakeSolver("ilqg"), box = MakeSolver("boxddp");
  il->Setup(p);
  box->Setup(p);
  const SolveResult& rb = box->Solve(p);
  ASSERT_TRUE(IsSuccess(rb.status)) << rb.message;
  bool active = false;
  for (const auto& u : rb.traj.us) active = active || std::abs(std::abs(u[0]) - 5) < 1e-9;
  ASSERT_FALSE(active) << "test premise: no bound active";
  const double jb = rb.cost;
  const SolveResult& ri = il->Solve(p);
  ASSERT_TRUE(IsSuccess(ri.status)) << ri.message;
  EXPECT_NEAR(ri.cost, jb, 1e-6 * std::abs(jb));
}

TEST(Ddp, BoundsHoldExactly) {
  ProblemConfig c = Config("chamber-steps", Penalty::kQuadratic);
  c.u_min = -0.3;
  c.u_max = 0.3;
  const Problem p = BuildProblem(c);
  for (const char* name : kDdpBackends) {
    auto s = MakeSolver(name);
    s->Setup(p);
    const SolveResult& r = s->Solve(p);
    // ilqg only clamps in its forward pass: feasible, but it need not converge here.
    if (std::string(name) != "ilqg") {
      ASSERT_TRUE(IsSuccess(r.status)) << name << " " << r.message;
    }
    int at_bound = 0;
    for (const auto& u : r.traj.us) {
      EXPECT_GE(u[0], c.u_min) << name;
      EXPECT_LE(u[0], c.u_max) << name;
      at_bound += (std::abs(std::abs(u[0]) - 0.3) < 1e-12);
    }
    EXPECT_GT(at_bound, 0) << name << ": the tightened bounds must be active for this test to mean anything";
  }
}

TEST(Ddp, BoxDdpBeatsClampingIlqgAtActiveBounds) {
  // The clamp-only baseline is not optimal when bounds are active.
  ProblemConfig c = Config("chamber-steps", Penalty::kQuadratic);
  c.u_min = -0.3;
  c.u_max = 0.3;
  const Problem p = BuildProblem(c);
  auto il = MakeSolver("ilqg"), box = MakeSolver("boxddp");
  il->Setup(p);
  box->Setup(p);
  const double jb = box->Solve(p).cost;
  const double ji = il->Solve(p).cost;
  EXPECT_LE(jb, ji * (1 + 1e-9));
}

TEST(Ddp, BoxDdpProjectsAnInfeasibleWarmStart) {
  const Problem p = BuildProblem(Config("chamber-sine", Penalty::kQuadratic));
  Trajectory warm;
  warm.Resize(p.N, p.nx(), p.nu());
  for (auto& u : warm.us) u[0] = 10.0;  // far outside [-2, 2]
  auto s = MakeSolver("boxddp");
  s->Setup(p);
  const SolveResult& r = s->Solve(p, &warm);
  ASSERT_TRUE(IsSuccess(r.status)) << r.message;
  for (const auto& u : r.traj.us) EXPECT_LE(u[0], p.u_max[0]);
}

TEST(Ddp, WarmStartFromOptimumAndShiftedHorizon) {
  for (const char* name : {"boxddp", "alddp", "ilqg"}) {
    Problem p = BuildProblem(Config("chamber-sine", Penalty::kQuadratic));
    auto s = MakeSolver(name);
    s->Setup(p);
    const SolveResult cold = s->Solve(p);
    ASSERT_TRUE(IsSuccess(cold.status)) << name;
    const SolveResult again = s->Solve(p, &cold.traj);
    EXPECT_LE(again.iterations, 2) << name;
    // Shift by one step: the previous solution shifted is a good guess.
    Trajectory shifted = cold.traj;
    for (int k = 0; k + 1 < p.N; ++k) shifted.us[k] = cold.traj.us[k + 1];
    p.x0 = cold.traj.xs[1];
    p.SetStartTime(p.t0 + p.dt);
    const SolveResult warm = s->Solve(p, &shifted);
    const SolveResult fresh = s->Solve(p);
    ASSERT_TRUE(IsSuccess(warm.status) && IsSuccess(fresh.status)) << name;
    EXPECT_LT(warm.iterations, fresh.iterations) << name;
    EXPECT_NEAR(warm.cost, fresh.cost, 1e-6 * std::abs(fresh.cost)) << name;
  }
}

// Dynamics whose step returns NaN once the command leaves a narrow band.
class NanDynamics final : public Dynamics {
 public:
  int nx() const override { return 1; }
  int nu() const override { return 1; }
  void Step(const StageView&, ConstVec x, ConstVec u, Vec xn, DynamicsData&) const override {
    xn[0] = (std::abs(u[0]) > 1e-3) ? std::nan("") : x[0] + u[0];
  }
  void StepDiff(const StageView& s, ConstVec x, ConstVec u, Vec xn, Mat fx, Mat fu, DynamicsData& d) const override {
    Step(s, x, u, xn, d);
    fx(0, 0) = 1;
    fu(0, 0) = 1;
  }
};

TEST(Ddp, NanDynamicsEndInAStatus) {
  auto lq = testing::MakeLqProblem(1, 1, 10, 7);
  Problem p = lq.problem;
  p.dynamics = std::make_shared<NanDynamics>();
  p.x0 = Eigen::VectorXd::Constant(1, 1.0);
  for (const char* name : kDdpBackends) {
    auto s = MakeSolver(name);
    s->Setup(p);
    const SolveResult& r = s->Solve(p);
    // Either the solver stays where the model is finite (u = 0 is finite here,
    // so it may only fail to improve) or it reports a non-success status; it
    // never returns a NaN marked as success.
    if (IsSuccess(r.status)) {
      EXPECT_TRUE(std::isfinite(r.cost)) << name;
    }
    p.x0[0] = std::nan("");
    const SolveResult& bad = s->Solve(p);
    EXPECT_EQ(bad.status, SolveStatus::kNonFinite) << name;
    p.x0[0] = 1.0;
  }
}

TEST(Ddp, HandBlocksEqualStacked) {
  const Problem p = BuildProblem(ShippedProblemConfig("hand-40"));
  auto blocks = MakeSolver("boxddp"), stacked = MakeSolver("boxddp");
  stacked->Set("separable", "stacked");
  blocks->Setup(p);
  stacked->Setup(p);
  const SolveResult rb = blocks->Solve(p);
  const SolveResult rs = stacked->Solve(p);
  ASSERT_TRUE(IsSuccess(rb.status)) << rb.message;
  ASSERT_TRUE(IsSuccess(rs.status)) << rs.message;
  EXPECT_NEAR(rb.cost, rs.cost, 1e-6 * std::abs(rs.cost));
}

TEST(Ddp, BlockPathIsIdenticalOnTwoThreads) {
  const Problem p = BuildProblem(ShippedProblemConfig("hand-40"));
  auto one = MakeSolver("boxddp"), two = MakeSolver("boxddp");
  two->Set("threads", "2");
  one->Setup(p);
  two->Setup(p);
  const SolveResult r1 = one->Solve(p);
  const SolveResult r2 = two->Solve(p);
  for (int k = 0; k < p.N; ++k) EXPECT_EQ(r1.traj.us[k], r2.traj.us[k]);
  EXPECT_EQ(r1.cost, r2.cost);
}

}  // namespace
}  // namespace pneuma
