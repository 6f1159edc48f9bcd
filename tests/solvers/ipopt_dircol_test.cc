// ipopt-dircol (direct collocation through Ipopt): a continuous LQ oracle,
// agreement with box-DDP within its discretization error, exact bounds, the
// valve-memory substitution on the joint, and what it refuses.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/chamber_dynamics.h"
#include "pneuma/problems/registry.h"
#include "pneuma/problems/tracking_cost.h"
#include "pneuma/solvers/registry.h"
#include "tests/solvers/lq_problem.h"

namespace pneuma {
namespace {

// exp(M) by scaling and squaring of a 30-term Taylor series (M small here).
Eigen::MatrixXd Expm(const Eigen::MatrixXd& M) {
  int squarings = 0;
  double norm = M.lpNorm<1>();
  while (norm > 0.5) {
    norm /= 2;
    ++squarings;
  }
  const Eigen::MatrixXd A = M / std::pow(2.0, squarings);
  Eigen::MatrixXd E = Eigen::MatrixXd::Identity(M.rows(), M.cols()), term = E;
  for (int i = 1; i <= 30; ++i) {
    term = term * A / i;
    E += term;
  }
  for (int i = 0; i < squarings; ++i) E = E * E;
  return E;
}

// xdot = Ac x + Bc u; F is its exact zero-order-hold discretization over dt.
class ContinuousLinear final : public Dynamics {
 public:
  ContinuousLinear(Eigen::MatrixXd Ac, Eigen::MatrixXd Bc, double dt) : Ac_(std::move(Ac)), Bc_(std::move(Bc)) {
    const int nx = static_cast<int>(Ac_.rows()), nu = static_cast<int>(Bc_.cols());
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(nx + nu, nx + nu);
    M.topLeftCorner(nx, nx) = Ac_ * dt;
    M.topRightCorner(nx, nu) = Bc_ * dt;
    const Eigen::MatrixXd E = Expm(M);
    Ad_ = E.topLeftCorner(nx, nx);
    Bd_ = E.topRightCorner(nx, nu);
  }
  int nx() const override { return static_cast<int>(Ac_.rows()); }
  int nu() const override { return static_cast<int>(Bc_.cols()); }
  void Step(const StageView&, ConstVec x, ConstVec u, Vec xn, DynamicsData&) const override { xn = Ad_ * x + Bd_ * u; }
  void StepDiff(const StageView&, ConstVec x, ConstVec u, Vec xn, Mat fx, Mat fu, DynamicsData&) const override {
    xn = Ad_ * x + Bd_ * u;
    fx = Ad_;
    fu = Bd_;
  }
  bool HasStepHessian() const override { return true; }
  void StepHessian(const StageView&, ConstVec, ConstVec, ConstVec, Mat H, DynamicsData&) const override { H.setZero(); }
  int nxc() const override { return nx(); }
  int ContinuousIndex(int i) const override { return i; }
  void Rate(const StageView&, ConstVec x, ConstVec u, Vec xdot) const override { xdot = Ac_ * x + Bc_ * u; }
  void RateDiff(const StageView&, ConstVec x, ConstVec u, Vec xdot, Mat fx, Mat fu) const override {
    xdot = Ac_ * x + Bc_ * u;
    fx = Ac_;
    fu = Bc_;
  }
  void RateHessian(const StageView&, ConstVec, ConstVec, ConstVec, Mat H) const override { H.setZero(); }
  const Eigen::MatrixXd& Ad() const { return Ad_; }
  const Eigen::MatrixXd& Bd() const { return Bd_; }

 private:
  Eigen::MatrixXd Ac_, Bc_, Ad_, Bd_;
};

struct ContinuousLq {
  std::shared_ptr<const ContinuousLinear> dyn;
  Eigen::MatrixXd Q, R, Qf;
  Problem p;
};

// A damped oscillator driven through one input, horizon T = N dt = 2 s.
ContinuousLq MakeContinuousLq(int N) {
  const double dt = 2.0 / N;
  Eigen::MatrixXd Ac(2, 2), Bc(2, 1);
  Ac << 0, 1, -4, -0.5;
  Bc << 0, 1;
  ContinuousLq c;
  c.dyn = std::make_shared<ContinuousLinear>(Ac, Bc, dt);
  c.Q = Eigen::MatrixXd::Identity(2, 2);
  c.R = 0.1 * Eigen::MatrixXd::Identity(1, 1);
  c.Qf = 10 * Eigen::MatrixXd::Identity(2, 2);
  c.p.name = "continuous-lq";
  c.p.N = N;
  c.p.dt = dt;
  c.p.dynamics = c.dyn;
  c.p.cost = MakeQuadraticCost(c.Q, c.R, c.Qf, Eigen::VectorXd::Zero(2));
  c.p.x0 = Eigen::Vector2d(1.0, 0.0);
  c.p.u_min = Eigen::VectorXd::Constant(1, -1e6);
  c.p.u_max = Eigen::VectorXd::Constant(1, 1e6);
  c.p.Resample();
  return c;
}

double DircolLqError(int N, const std::string& scheme) {
  const ContinuousLq lq = MakeContinuousLq(N);
  const auto us = testing::RiccatiControls(lq.dyn->Ad(), lq.dyn->Bd(), lq.Q, lq.R, lq.Qf, lq.p.x0, N);
  auto dc = MakeSolver("ipopt-dircol");
  dc->Set("scheme", scheme);
  dc->Setup(lq.p);
  const SolveResult& r = dc->Solve(lq.p);
  EXPECT_EQ(r.status, SolveStatus::kConverged) << r.message;
  double err = 0;
  for (int k = 0; k < N; ++k) err = std::max(err, std::abs(r.traj.us[k][0] - us[k][0]));
  return err;
}

// Measured max |u - u_riccati| (the Riccati solution of the exactly
// discretized system; |u| <= ~1): Hermite-Simpson 4.2e-7 at N = 40 (dt 0.05 s),
// 2.7e-8 at N = 80 (ratio 15.8: fourth order); trapezoidal 2.3e-3 at N = 40,
// 5.9e-4 at N = 80 (ratio 3.9: second order).
TEST(IpoptDircol, ContinuousLqWithinDiscretizationError) {
  const double hs40 = DircolLqError(40, "hermite-simpson"), hs80 = DircolLqError(80, "hermite-simpson");
  const double tr40 = DircolLqError(40, "trapezoidal"), tr80 = DircolLqError(80, "trapezoidal");
  std::printf("[dircol LQ] max |u - u_riccati|: hermite-simpson N=40 %.3g N=80 %.3g; trapezoidal N=40 %.3g N=80 %.3g\n",
              hs40, hs80, tr40, tr80);
  EXPECT_LT(hs40, 2e-6);
  EXPECT_LT(hs80, hs40 / 8);  // fourth order: halving dt gains ~16x
  EXPECT_LT(tr40, 5e-3);
  EXPECT_LT(tr80, tr40 / 3);  // second order: ~4x
  EXPECT_LT(hs40, tr40);
}

TEST(IpoptDircol, RefusesModelsWithoutContinuousForm) {
  const auto lq = testing::MakeLqProblem(3, 1, 10, 1);  // MakeLinearDynamics: discrete only
  auto dc = MakeSolver("ipopt-dircol");
  EXPECT_NE(dc->ExplainUnsupported(lq.problem), "");
  EXPECT_THROW(dc->Setup(lq.problem), std::invalid_argument);
}

// Block by block each hand actuator has a continuous form; stacked it has none.
TEST(IpoptDircol, SeparableOnlyBlockByBlock) {
  ProblemConfig c = ShippedProblemConfig("hand-40");
  c.hand_config.n_act = 4;
  const Problem hand = BuildProblem(c);
  auto dc = MakeSolver("ipopt-dircol"), box = MakeSolver("boxddp");
  EXPECT_EQ(dc->ExplainUnsupported(hand), "");
  dc->Setup(hand);
  box->Setup(hand);
  const SolveResult& r = dc->Solve(hand);
  ASSERT_TRUE(IsSuccess(r.status)) << r.message;
  const double j_box = box->Solve(hand).cost;
  std::printf("[dircol hand-4 blocks] J %.10g, boxddp %.10g, rel gap %.2g\n", r.cost, j_box, (r.cost - j_box) / j_box);
  EXPECT_LT(std::abs(r.cost - j_box), 1e-4 * j_box);
  dc->Set("separable", "stacked");
  EXPECT_NE(dc->ExplainUnsupported(hand), "");
  EXPECT_THROW(dc->Setup(hand), std::invalid_argument);
}

ProblemConfig Config(const std::string& name, Penalty penalty = Penalty::kQuadratic) {
  ProblemConfig c = ShippedProblemConfig(name);
  c.cost.penalty = penalty;
  return c;
}

// Measured J gaps (dircol rolled out through F vs box-DDP), relative:
// chamber-sine 4.8e-7 (quadratic) / 6.2e-5 (smooth_abs), chamber-steps
// 5.5e-8 / 6.9e-6, chamber-random 6.7e-8 / 9.2e-6.
TEST(IpoptDircol, AgreesWithBoxDdpWithinDiscretizationError) {
  for (const char* name : {"chamber-sine", "chamber-steps", "chamber-random"}) {
    for (Penalty pen : {Penalty::kQuadratic, Penalty::kSmoothAbs}) {
      const Problem p = BuildProblem(Config(name, pen));
      auto dc = MakeSolver("ipopt-dircol"), box = MakeSolver("boxddp");
      dc->Setup(p);
      box->Setup(p);
      const SolveResult& rd = dc->Solve(p);
      const SolveResult& rb = box->Solve(p);
      ASSERT_TRUE(IsSuccess(rd.status)) << name << " " << rd.message << " " << rd.native_name;
      ASSERT_TRUE(IsSuccess(rb.status)) << name << " " << rb.message;
      const double gap = (rd.cost - rb.cost) / rb.cost;
      std::printf("[%s %s] J ipopt-dircol %.10g (objective %.10g, %d it, %.3f s) boxddp %.10g rel gap %.2g\n", name,
                  pen == Penalty::kQuadratic ? "quadratic" : "smooth_abs", rd.cost, rd.objective, rd.iterations,
                  rd.timings.solve_s, rb.cost, gap);
      EXPECT_LT(std::abs(gap), 1e-4) << name;
      EXPECT_GT(gap, -1e-9) << name;  // box-DDP's optimum of the discrete problem is the lower bound
      EXPECT_NEAR(rd.objective, rd.cost, 1e-3 * rd.cost);
    }
  }
}

TEST(IpoptDircol, BoundsHoldExactly) {
  ProblemConfig c = Config("chamber-steps");
  c.u_min = -0.3;
  c.u_max = 0.3;
  const Problem p = BuildProblem(c);
  for (const char* scheme : {"hermite-simpson", "trapezoidal"}) {
    auto dc = MakeSolver("ipopt-dircol");
    dc->Set("scheme", scheme);
    dc->Setup(p);
    const SolveResult& r = dc->Solve(p);
    ASSERT_TRUE(IsSuccess(r.status)) << scheme << " " << r.message;
    double worst = 0;
    int active = 0;
    for (int k = 0; k < p.N; ++k) {
      worst = std::max({worst, p.u_min[0] - r.traj.us[k][0], r.traj.us[k][0] - p.u_max[0]});
      active += std::abs(std::abs(r.traj.us[k][0]) - 0.3) < 1e-6;
    }
    std::printf("[dircol bounds %s] J %.10g, %d stages at a bound, worst violation %.2g\n", scheme, r.cost, active,
                worst);
    EXPECT_LE(worst, 1e-9);
    EXPECT_GT(active, 0);
  }
}

// The joint has four continuous states and two valve memories (w = u_{k-1}),
// the thin plate is stiff: dircol must still land near box-DDP's J.
TEST(IpoptDircol, SolvesJointAndThinPlate) {
  for (const char* name : {"joint-1dof", "chamber-thinplate"}) {
    const Problem p = BuildProblem(Config(name));
    auto dc = MakeSolver("ipopt-dircol"), box = MakeSolver("boxddp");
    dc->Setup(p);
    box->Setup(p);
    const SolveResult& rd = dc->Solve(p);
    const SolveResult& rb = box->Solve(p);
    ASSERT_TRUE(IsSuccess(rd.status)) << name << " " << rd.message << " " << rd.native_name;
    ASSERT_TRUE(IsSuccess(rb.status)) << name << " " << rb.message;
    const double gap = (rd.cost - rb.cost) / rb.cost;
    std::printf("[%s] J ipopt-dircol %.10g (%d it, %.3f s) boxddp %.10g rel gap %.2g\n", name, rd.cost,
                rd.iterations, rd.timings.solve_s, rb.cost, gap);
    EXPECT_LT(std::abs(gap), 1e-3) << name;
  }
}

TEST(IpoptDircol, PathConstraintsAtNodes) {
  ProblemConfig c = Config("chamber-sine");
  c.constraints.has_p_max = true;
  c.constraints.p_max_kPa = 480;
  c.constraints.has_du_max = true;
  c.constraints.du_max = 0.05;
  const Problem p = BuildProblem(c);
  auto dc = MakeSolver("ipopt-dircol");
  dc->Setup(p);
  const SolveResult& r = dc->Solve(p);
  ASSERT_TRUE(IsSuccess(r.status)) << r.message << " " << r.native_name;
  std::printf("[dircol constraints] J %.10g, %d it, max violation through F %.2g\n", r.cost, r.iterations,
              r.max_constraint_violation);
  // The rate limit holds exactly (it reads only u); the ceiling holds at the
  // collocation nodes, so through F it is met up to the discretization error.
  EXPECT_LE(r.max_constraint_violation, 1e-4);
}

TEST(IpoptDircol, WarmStartFromOptimumTakesFewIterations) {
  const Problem p = BuildProblem(Config("chamber-sine"));
  auto dc = MakeSolver("ipopt-dircol");
  dc->Setup(p);
  const SolveResult& cold = dc->Solve(p);
  ASSERT_TRUE(IsSuccess(cold.status));
  const int cold_iterations = cold.iterations;
  const Trajectory optimum = cold.traj;  // xs are the rollout through F; xc is taken from them
  const SolveResult& warm = dc->Solve(p, &optimum);
  std::printf("[dircol warm start] cold %d it, warm %d it\n", cold_iterations, warm.iterations);
  EXPECT_TRUE(IsSuccess(warm.status)) << warm.message;
  EXPECT_LE(warm.iterations, 10);
}

}  // namespace
}  // namespace pneuma
