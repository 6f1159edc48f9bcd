// The policy the reply path evaluates: held feed-forward, interpolated
// nominal state, scaled feedback, horizon end.
#include <gtest/gtest.h>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/solvers/policy.h"

namespace pneuma {
namespace {

SolveResult ThreeSteps() {
  SolveResult r;
  r.traj.Resize(3, 2, 1);
  for (int k = 0; k < 3; ++k) r.traj.us[k][0] = 0.1 * (k + 1);
  for (int k = 0; k <= 3; ++k) r.traj.xs[k] << 0.2 + 0.1 * k, 0.0;
  r.K.ResizeDense(3, 1, 2);
  for (int k = 0; k < 3; ++k) r.K.Row(k, 0)[0] = -2.0;
  r.has_gains = true;
  return r;
}

TEST(Policy, HeldFeedForwardInterpolatedNominalScaledFeedback) {
  Policy p;
  p.Resize(3, 2, 1);
  p.Assign(ThreeSteps(), 3, 1.0, 0.005, 42);
  double u = 0;
  EXPECT_TRUE(p.Action(1.0, nullptr, 0.2, &u));
  EXPECT_DOUBLE_EQ(u, 0.1);
  // A node time computed another way (a clock in ns) still selects that node.
  EXPECT_TRUE(p.Action(1.0 + 0.005 * (1 - 1e-12), nullptr, 0.2, &u));
  EXPECT_DOUBLE_EQ(u, 0.2);
  // Half way through step 1 the nominal pressure is 0.35; measured 0.45:
  // u = 0.2 + 0.5 * (-2) * (0.45 - 0.35).
  const double x[2] = {0.45, 0.0};
  EXPECT_TRUE(p.Action(1.0075, x, 0.5, &u));
  EXPECT_NEAR(u, 0.2 - 0.1, 1e-12);
  // Past the horizon: the last command, and false.
  EXPECT_FALSE(p.Action(1.02, nullptr, 0.2, &u));
  EXPECT_DOUBLE_EQ(u, 0.3);
  EXPECT_EQ(p.stamp_ns(), 42u);
}

// A separable problem's policy stores only each input's own block of gains;
// it must act exactly like the dense policy on block-diagonal gains, whether
// it is given block-pattern gains (the block path) or dense ones (stacked).
TEST(Policy, BlockPatternActsLikeDenseGains) {
  const Problem p = BuildProblem(ShippedProblemConfig("hand-40"));
  ASSERT_TRUE(p.separable());
  const int N = 5, nx = p.nx(), nu = p.nu();
  SolveResult blocks, dense;
  for (SolveResult* r : {&blocks, &dense}) {
    r->traj.Resize(N, nx, nu);
    r->has_gains = true;
    for (int k = 0; k < N; ++k) r->traj.us[k].setLinSpaced(nu, -0.5, 0.5 + k);
    for (int k = 0; k <= N; ++k) r->traj.xs[k].setLinSpaced(nx, 0.1, 0.2 + 0.01 * k);
  }
  blocks.K.Resize(N, p);
  dense.K.ResizeDense(N, nu, nx);
  for (int k = 0; k < N; ++k)
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < blocks.K.cols(i); ++j) {
        const double g = -1.0 - 0.1 * i - 0.01 * j - 0.001 * k;
        blocks.K.Row(k, i)[j] = g;
        dense.K.Row(k, i)[blocks.K.col0(i) + j] = g;
      }
  EXPECT_EQ(blocks.K.cols(3), 2);  // two states per chamber block
  Policy reference, from_blocks, from_dense;
  reference.Resize(N, nx, nu);
  from_blocks.Resize(N, p);
  from_dense.Resize(N, p);
  reference.Assign(dense, N, 0.0, p.dt, 1);
  from_blocks.Assign(blocks, N, 0.0, p.dt, 1);
  from_dense.Assign(dense, N, 0.0, p.dt, 1);
  Eigen::VectorXd x = Eigen::VectorXd::Constant(nx, 0.9);  // far from the nominal in every block
  Eigen::VectorXd u_ref(nu), u_blocks(nu), u_dense(nu);
  for (double t : {0.0, 0.7 * p.dt, 3.2 * p.dt}) {
    reference.Action(t, x.data(), 0.2, u_ref.data());
    from_blocks.Action(t, x.data(), 0.2, u_blocks.data());
    from_dense.Action(t, x.data(), 0.2, u_dense.data());
    EXPECT_LT((u_ref - u_blocks).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_LT((u_ref - u_dense).cwiseAbs().maxCoeff(), 1e-15);
    Eigen::VectorXd u_ff(nu);  // the feedback term is really exercised
    reference.Action(t, nullptr, 0.2, u_ff.data());
    EXPECT_GT((u_ref - u_ff).cwiseAbs().minCoeff(), 1e-3);
  }
}

}  // namespace
}  // namespace pneuma
