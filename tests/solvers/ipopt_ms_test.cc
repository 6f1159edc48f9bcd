// ipopt-ms (multiple shooting through Ipopt): the LQ oracle, agreement with
// box-DDP and AL-DDP, exact bounds and active sets, path constraints, the
// shipped coupled / separable / stiff problems, and the warm start.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/solvers/registry.h"
#include "tests/solvers/lq_problem.h"

namespace pneuma {
namespace {

double MaxControlError(const Trajectory& t, const std::vector<Eigen::VectorXd>& us) {
  double e = 0;
  for (size_t k = 0; k < us.size(); ++k) e = std::max(e, (t.us[k] - us[k]).lpNorm<Eigen::Infinity>());
  return e;
}

double BoundViolation(const Problem& p, const Trajectory& t) {
  double worst = 0;
  for (int k = 0; k < p.N; ++k)
    worst = std::max({worst, (p.u_min - t.us[k]).maxCoeff(), (t.us[k] - p.u_max).maxCoeff()});
  return worst;
}

ProblemConfig Config(const std::string& name, Penalty penalty = Penalty::kQuadratic) {
  ProblemConfig c = ShippedProblemConfig(name);
  c.cost.penalty = penalty;
  return c;
}

const char* PenaltyName(Penalty p) { return p == Penalty::kQuadratic ? "quadratic" : "smooth_abs"; }

TEST(IpoptMs, LqOracle) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const auto lq = testing::MakeLqProblem(4, 2, 30, seed);
    const auto us = testing::RiccatiControls(lq.A, lq.B, lq.Q, lq.R, lq.Qf, lq.problem.x0, lq.problem.N);
    auto solver = MakeSolver("ipopt-ms");
    solver->Setup(lq.problem);
    const SolveResult& r = solver->Solve(lq.problem);
    EXPECT_EQ(r.status, SolveStatus::kConverged) << r.message << " " << r.native_name;
    const double err = MaxControlError(r.traj, us);
    std::printf("[ipopt-ms LQ seed %u] iterations %d, max |u - u_riccati| = %.3g\n", seed, r.iterations, err);
    EXPECT_LT(err, 1e-7) << "seed " << seed;
    EXPECT_EQ(r.native_status, 0);
    EXPECT_EQ(r.native_name, "Solve_Succeeded");
  }
}

TEST(IpoptMs, AgreesWithBoxDdp) {
  for (const char* name : {"chamber-sine", "chamber-steps", "chamber-random"}) {
    for (Penalty pen : {Penalty::kQuadratic, Penalty::kSmoothAbs}) {
      const Problem p = BuildProblem(Config(name, pen));
      auto ms = MakeSolver("ipopt-ms"), box = MakeSolver("boxddp");
      ms->Setup(p);
      box->Setup(p);
      const SolveResult& rm = ms->Solve(p);
      const SolveResult& rb = box->Solve(p);
      ASSERT_TRUE(IsSuccess(rm.status)) << name << " " << rm.message << " " << rm.native_name;
      ASSERT_TRUE(IsSuccess(rb.status)) << name << " " << rb.message;
      const double gap = std::abs(rm.cost - rb.cost) / std::abs(rb.cost);
      std::printf("[%s %s] J ipopt-ms %.10g (%d it, %.3f s) boxddp %.10g (%d it, %.3f s) rel gap %.2g\n", name,
                  PenaltyName(pen), rm.cost, rm.iterations, rm.timings.solve_s, rb.cost, rb.iterations,
                  rb.timings.solve_s, gap);
      EXPECT_LT(gap, 1e-6) << name << " " << PenaltyName(pen);
      // Ipopt's own objective is J on its (feasible to 1e-9) shooting states.
      EXPECT_NEAR(rm.objective, rm.cost, 1e-6 * std::abs(rm.cost));
      EXPECT_FALSE(rm.trace.empty());
      EXPECT_LE(BoundViolation(p, rm.traj), 1e-9);
    }
  }
}

TEST(IpoptMs, ActiveBoundsMatchBoxDdp) {
  ProblemConfig c = Config("chamber-steps");
  c.u_min = -0.3;
  c.u_max = 0.3;
  const Problem p = BuildProblem(c);
  auto ms = MakeSolver("ipopt-ms"), box = MakeSolver("boxddp");
  ms->Setup(p);
  box->Setup(p);
  const SolveResult& rm = ms->Solve(p);
  const SolveResult& rb = box->Solve(p);
  ASSERT_TRUE(IsSuccess(rm.status)) << rm.message;
  ASSERT_TRUE(IsSuccess(rb.status)) << rb.message;
  EXPECT_LE(BoundViolation(p, rm.traj), 1e-9);
  int active = 0, mismatched = 0;
  for (int k = 0; k < p.N; ++k) {
    auto at_bound = [&](const Trajectory& t) {
      return std::abs(t.us[k][0] - p.u_min[0]) < 1e-6 || std::abs(t.us[k][0] - p.u_max[0]) < 1e-6;
    };
    active += at_bound(rm.traj);
    mismatched += at_bound(rm.traj) != at_bound(rb.traj);
  }
  std::printf("[active bounds] %d of %d stages at a bound, %d mismatched; J ms %.10g boxddp %.10g\n", active, p.N,
              mismatched, rm.cost, rb.cost);
  EXPECT_GT(active, 0);
  EXPECT_EQ(mismatched, 0);
  EXPECT_NEAR(rm.cost, rb.cost, 1e-6 * std::abs(rb.cost));
}

TEST(IpoptMs, PathConstraints) {
  ProblemConfig c = Config("chamber-sine");
  c.constraints.has_p_max = true;
  c.constraints.p_max_kPa = 480;
  c.constraints.has_du_max = true;
  c.constraints.du_max = 0.05;
  const Problem p = BuildProblem(c);
  auto ms = MakeSolver("ipopt-ms");
  ms->Setup(p);
  const SolveResult& rm = ms->Solve(p);
  ASSERT_TRUE(IsSuccess(rm.status)) << rm.message << " " << rm.native_name;
  std::printf("[constraints] ipopt-ms J %.10g, %d it, max violation %.2g\n", rm.cost, rm.iterations,
              rm.max_constraint_violation);
  EXPECT_LE(rm.max_constraint_violation, 1e-6);
  auto al = MakeSolver("alddp");
  al->Setup(p);
  const SolveResult& ra = al->Solve(p);
  std::printf("[constraints] alddp %s J %.10g, %d it, max violation %.2g, rel gap %.2g\n", StatusName(ra.status),
              ra.cost, ra.iterations, ra.max_constraint_violation, std::abs(ra.cost - rm.cost) / rm.cost);
  if (IsSuccess(ra.status)) {
    EXPECT_NEAR(ra.cost, rm.cost, 1e-5 * rm.cost);
  }
}

TEST(IpoptMs, SolvesJointAndThinPlate) {
  for (const char* name : {"joint-1dof", "chamber-thinplate"}) {
    const Problem p = BuildProblem(Config(name));
    auto ms = MakeSolver("ipopt-ms");
    ms->Setup(p);
    const SolveResult& r = ms->Solve(p);
    std::printf("[%s] ipopt-ms %s J %.10g, %d it, %.3f s (%s)\n", name, StatusName(r.status), r.cost, r.iterations,
                r.timings.solve_s, r.native_name.c_str());
    EXPECT_TRUE(IsSuccess(r.status)) << name << " " << r.message;
    EXPECT_EQ(r.native_name, "Solve_Succeeded");  // both models have StepHessian: no L-BFGS note
    if (p.constraints.empty()) {
      auto box = MakeSolver("boxddp");
      box->Setup(p);
      const SolveResult& rb = box->Solve(p);
      std::printf("[%s] boxddp %s J %.10g, rel gap %.2g\n", name, StatusName(rb.status), rb.cost,
                  std::abs(rb.cost - r.cost) / std::abs(r.cost));
    }
  }
}

TEST(IpoptMs, Hand40StackedEqualsBlocks) {
  const Problem p = BuildProblem(Config("hand-40"));
  auto blocks = MakeSolver("ipopt-ms"), stacked = MakeSolver("ipopt-ms");
  stacked->Set("separable", "stacked");
  blocks->Setup(p);
  stacked->Setup(p);
  const SolveResult& rb = blocks->Solve(p);
  const SolveResult& rs = stacked->Solve(p);
  std::printf("[hand-40] blocks %s J %.10g (%.3f s); stacked %s J %.10g (%d it, %.3f s)\n", StatusName(rb.status),
              rb.cost, rb.timings.solve_s, StatusName(rs.status), rs.cost, rs.iterations, rs.timings.solve_s);
  ASSERT_TRUE(IsSuccess(rb.status)) << rb.message;
  ASSERT_TRUE(IsSuccess(rs.status)) << rs.message;
  EXPECT_NEAR(rb.cost, rs.cost, 1e-6 * std::abs(rb.cost));
}

TEST(IpoptMs, WarmStartFromOptimumTakesFewIterations) {
  const Problem p = BuildProblem(Config("chamber-sine", Penalty::kSmoothAbs));
  auto ms = MakeSolver("ipopt-ms");
  ms->Setup(p);
  const SolveResult& cold = ms->Solve(p);
  ASSERT_TRUE(IsSuccess(cold.status));
  const int cold_iterations = cold.iterations;
  const double cold_cost = cold.cost;
  const Trajectory optimum = cold.traj;
  const SolveResult& warm = ms->Solve(p, &optimum);
  std::printf("[warm start] cold %d it, warm %d it (%s), J %.10g -> %.10g\n", cold_iterations, warm.iterations,
              warm.native_name.c_str(), cold_cost, warm.cost);
  EXPECT_TRUE(IsSuccess(warm.status)) << warm.message;
  EXPECT_LE(warm.iterations, 5);
  EXPECT_NEAR(warm.cost, cold_cost, 1e-8 * cold_cost);
}

TEST(IpoptMs, LbfgsOptionAndSettings) {
  const Problem p = BuildProblem(Config("chamber-sine"));
  auto ms = MakeSolver("ipopt-ms");
  ms->Set("hessian", "lbfgs");
  EXPECT_THROW(ms->Set("hessian", "bfgs"), std::invalid_argument);
  EXPECT_THROW(ms->Set("linear_solver", "nope"), std::invalid_argument);
  const auto described = ms->DescribeSettings();
  EXPECT_EQ(described.at("hessian"), "lbfgs");
  EXPECT_EQ(described.at("linear_solver"), "mumps");
  ms->Setup(p);
  const SolveResult& r = ms->Solve(p);
  std::printf("[lbfgs] %s J %.10g, %d it\n", StatusName(r.status), r.cost, r.iterations);
  EXPECT_NE(r.native_name.find("limited-memory"), std::string::npos);
  EXPECT_TRUE(r.status == SolveStatus::kConverged || r.status == SolveStatus::kAcceptable ||
              r.status == SolveStatus::kMaxIterations);
}

// CVODES offers no StepHessian: the backend falls back to L-BFGS by itself
// and says so. Measured: Solved_To_Acceptable_Level after ~160 iterations,
// J within 1e-9 relative of box-DDP.
TEST(IpoptMs, CvodesFallsBackToLbfgs) {
  ProblemConfig c = Config("chamber-thinplate");
  c.integrator.kind = Integrator::kCvodes;
  const Problem p = BuildProblem(c);
  auto ms = MakeSolver("ipopt-ms"), box = MakeSolver("boxddp");
  ms->Setup(p);
  box->Setup(p);
  const SolveResult& r = ms->Solve(p);
  const SolveResult& rb = box->Solve(p);
  std::printf("[cvodes] ipopt-ms %s J %.10g, %d it (%s); boxddp J %.10g\n", StatusName(r.status), r.cost,
              r.iterations, r.native_name.c_str(), rb.cost);
  EXPECT_NE(r.native_name.find("limited-memory"), std::string::npos);
  EXPECT_TRUE(IsSuccess(r.status)) << r.message;
  EXPECT_NEAR(r.cost, rb.cost, 1e-6 * rb.cost);
}

TEST(IpoptMs, TraceRecordsIpoptIterations) {
  const Problem p = BuildProblem(Config("chamber-sine"));
  auto ms = MakeSolver("ipopt-ms");
  ms->Setup(p);
  const SolveResult& r = ms->Solve(p);
  ASSERT_TRUE(IsSuccess(r.status));
  ASSERT_EQ(static_cast<int>(r.trace.size()), r.iterations + 1);  // iteration 0 is the starting point
  for (size_t i = 0; i < r.trace.size(); ++i) {
    EXPECT_EQ(r.trace[i].iteration, static_cast<int>(i));
    EXPECT_LE(r.trace[i].regularization, 0.0);  // log10(mu), mu <= 1
    if (i > 0) {
      EXPECT_GE(r.trace[i].wall_time_s, r.trace[i - 1].wall_time_s);
    }
  }
  EXPECT_NEAR(r.trace.back().cost, r.objective, 1e-12 * r.objective);
  EXPECT_LE(r.trace.back().max_violation, 1e-9);
  EXPECT_LE(r.primal_infeasibility, 1e-9);
  EXPECT_LE(r.dual_infeasibility, 1e-7);
}

TEST(IpoptMs, ShorterHorizonAfterSetup) {
  ProblemConfig c = Config("chamber-sine");
  const Problem full = BuildProblem(c);
  c.N = 40;
  const Problem shorter = BuildProblem(c);
  auto ms = MakeSolver("ipopt-ms"), ref = MakeSolver("ipopt-ms");
  ms->Setup(full, 100);
  ref->Setup(shorter);
  const double j_short = ms->Solve(shorter).cost;
  EXPECT_TRUE(IsSuccess(ms->last_result().status));
  EXPECT_NEAR(j_short, ref->Solve(shorter).cost, 1e-9 * j_short);
  EXPECT_TRUE(IsSuccess(ms->Solve(full).status));
}

TEST(IpoptMs, BlockThreadsGiveIdenticalResults) {
  ProblemConfig c = Config("hand-40");
  c.hand_config.n_act = 6;
  const Problem p = BuildProblem(c);
  auto one = MakeSolver("ipopt-ms"), two = MakeSolver("ipopt-ms");
  two->Set("threads", "2");
  one->Setup(p);
  two->Setup(p);
  const SolveResult& r1 = one->Solve(p);
  const SolveResult& r2 = two->Solve(p);
  ASSERT_TRUE(IsSuccess(r1.status));
  ASSERT_TRUE(IsSuccess(r2.status));
  EXPECT_EQ(r1.cost, r2.cost);
  for (int k = 0; k < p.N; ++k) EXPECT_EQ(r1.traj.us[k], r2.traj.us[k]);
}

}  // namespace
}  // namespace pneuma
