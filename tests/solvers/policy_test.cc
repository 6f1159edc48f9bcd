// The policy the reply path evaluates: held feed-forward, interpolated
// nominal state, scaled feedback, horizon end.
#include <gtest/gtest.h>

#include "solvers/policy.h"

namespace pneuma {
namespace {

SolveResult ThreeSteps() {
  SolveResult r;
  r.traj.Resize(3, 2, 1);
  for (int k = 0; k < 3; ++k) r.traj.us[k][0] = 0.1 * (k + 1);
  for (int k = 0; k <= 3; ++k) r.traj.xs[k] << 0.2 + 0.1 * k, 0.0;
  r.K.assign(3, Eigen::MatrixXd::Zero(1, 2));
  for (auto& K : r.K) K(0, 0) = -2.0;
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

}  // namespace
}  // namespace pneuma
