// Failure is a status: NaN models, infeasible constraints, iteration and time
// limits end in a non-success SolveStatus (never a crash or an exception),
// for both Ipopt backends; and an MPC-style shifted warm start still solves.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/problems/tracking_cost.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One continuous state that every evaluation turns into NaN.
class NanDynamics final : public Dynamics {
 public:
  int nx() const override { return 1; }
  int nu() const override { return 1; }
  void Step(const StageView&, ConstVec, ConstVec, Vec xn, DynamicsData&) const override { xn.setConstant(kNaN); }
  void StepDiff(const StageView&, ConstVec, ConstVec, Vec xn, Mat fx, Mat fu, DynamicsData&) const override {
    xn.setConstant(kNaN);
    fx.setConstant(kNaN);
    fu.setConstant(kNaN);
  }
  bool HasStepHessian() const override { return true; }
  void StepHessian(const StageView&, ConstVec, ConstVec, ConstVec, Mat H, DynamicsData&) const override {
    H.setConstant(kNaN);
  }
  int nxc() const override { return 1; }
  int ContinuousIndex(int) const override { return 0; }
  void Rate(const StageView&, ConstVec, ConstVec, Vec xdot) const override { xdot.setConstant(kNaN); }
  void RateDiff(const StageView&, ConstVec, ConstVec, Vec xdot, Mat fx, Mat fu) const override {
    xdot.setConstant(kNaN);
    fx.setConstant(kNaN);
    fu.setConstant(kNaN);
  }
  void RateHessian(const StageView&, ConstVec, ConstVec, ConstVec, Mat H) const override { H.setConstant(kNaN); }
};

Problem NanProblem() {
  Problem p;
  p.name = "nan";
  p.N = 10;
  p.dt = 0.01;
  p.dynamics = std::make_shared<NanDynamics>();
  p.cost = MakeQuadraticCost(Eigen::MatrixXd::Identity(1, 1), Eigen::MatrixXd::Identity(1, 1),
                             Eigen::MatrixXd::Identity(1, 1), Eigen::VectorXd::Ones(1));
  p.x0 = Eigen::VectorXd::Zero(1);
  p.u_min = Eigen::VectorXd::Constant(1, -1);
  p.u_max = Eigen::VectorXd::Constant(1, 1);
  p.Resample();
  return p;
}

const char* kIpopt[] = {"ipopt-ms", "ipopt-dircol"};

TEST(IpoptFailure, NanDynamicsIsAStatus) {
  const Problem p = NanProblem();
  for (const char* name : kIpopt) {
    auto s = MakeSolver(name);
    s->Setup(p);
    const SolveResult& r = s->Solve(p);
    std::printf("[nan %s] %s (%s): %s\n", name, StatusName(r.status), r.native_name.c_str(), r.message);
    EXPECT_FALSE(IsSuccess(r.status)) << name;
    EXPECT_EQ(r.status, SolveStatus::kNonFinite) << name;
    ASSERT_EQ(static_cast<int>(r.traj.us.size()), p.N);
  }
}

TEST(IpoptFailure, InfeasiblePressureCeilingIsAStatus) {
  ProblemConfig c = ShippedProblemConfig("chamber-sine");
  c.constraints.has_p_max = true;
  c.constraints.p_max_kPa = 50;  // below x0's 101.325 kPa and below what venting can reach
  const Problem p = BuildProblem(c);
  for (const char* name : kIpopt) {
    auto s = MakeSolver(name);
    s->Setup(p);
    const SolveResult& r = s->Solve(p);
    std::printf("[infeasible %s] %s (%s) after %d it, violation %.3g\n", name, StatusName(r.status),
                r.native_name.c_str(), r.iterations, r.max_constraint_violation);
    EXPECT_FALSE(IsSuccess(r.status)) << name;
    EXPECT_EQ(r.status, SolveStatus::kInfeasible) << name << " " << r.message;
    EXPECT_GT(r.max_constraint_violation, 0.04);  // >= 101.325 - 50 kPa in MPa
  }
}

TEST(IpoptFailure, IterationAndTimeLimits) {
  const Problem p = BuildProblem(ShippedProblemConfig("chamber-sine"));
  for (const char* name : kIpopt) {
    auto s = MakeSolver(name);
    s->Set("max_iterations", "3");
    s->Setup(p);
    EXPECT_EQ(s->Solve(p).status, SolveStatus::kMaxIterations) << name;
    EXPECT_EQ(s->last_result().iterations, 3) << name;
    auto t = MakeSolver(name);
    t->Set("time_limit_s", "1e-9");
    t->Setup(p);
    EXPECT_EQ(t->Solve(p).status, SolveStatus::kTimeLimit) << name << " " << t->last_result().native_name;
  }
}

TEST(IpoptFailure, UnchangedShapeRequired) {
  const Problem p = BuildProblem(ShippedProblemConfig("chamber-sine"));
  const Problem joint = BuildProblem(ShippedProblemConfig("joint-1dof"));
  auto s = MakeSolver("ipopt-ms");
  s->Setup(p);
  EXPECT_EQ(s->Solve(joint).status, SolveStatus::kBackendFailure);  // the base class refuses, no crash
  EXPECT_TRUE(IsSuccess(s->Solve(p).status));
}

// Receding horizon: shift the problem and the previous optimum by a few
// steps; the saved duals have the same shape and are reused.
TEST(IpoptFailure, ShiftedWarmStartSolves) {
  Problem p = BuildProblem(ShippedProblemConfig("chamber-sine"));
  for (const char* name : kIpopt) {
    p.SetStartTime(0.0);
    p.x0 = BuildProblem(ShippedProblemConfig("chamber-sine")).x0;
    auto s = MakeSolver(name);
    s->Setup(p);
    const SolveResult& cold = s->Solve(p);
    ASSERT_TRUE(IsSuccess(cold.status));
    const int cold_iterations = cold.iterations;
    Trajectory warm = cold.traj;
    const int shift = 5;
    p.x0 = warm.xs[shift];
    p.SetStartTime(shift * p.dt);
    for (int k = 0; k < p.N; ++k) warm.us[k] = cold.traj.us[std::min(k + shift, p.N - 1)];
    for (int k = 0; k <= p.N; ++k) warm.xs[k] = cold.traj.xs[std::min(k + shift, p.N)];
    const SolveResult& r = s->Solve(p, &warm);
    std::printf("[mpc shift %s] cold %d it, shifted warm start %d it, %s\n", name, cold_iterations, r.iterations,
                StatusName(r.status));
    EXPECT_TRUE(IsSuccess(r.status)) << name << " " << r.message;
  }
}

}  // namespace
}  // namespace pneuma
