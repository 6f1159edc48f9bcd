// The progress ETA's prior: entries are weighed by what they cost, so a
// study whose last entries are hand-40 Ipopt solves does not promise seconds.
#include <gtest/gtest.h>

#include "pneuma/problems/registry.h"
#include "pneuma/runners/studies/expected_cost.h"
#include "pneuma/runners/studies/progress.h"

namespace pneuma {
namespace {

TEST(ExpectedCost, HandIpoptOutweighsChamberDdpByOrdersOfMagnitude) {
  const ProblemConfig chamber = ShippedProblemConfig("chamber-sine"), hand = ShippedProblemConfig("hand-40");
  const double ddp_chamber = ExpectedSolveCost(chamber, "boxddp");
  EXPECT_GT(ExpectedSolveCost(hand, "boxddp"), 20 * ddp_chamber);  // 40 blocks
  EXPECT_GT(ExpectedSolveCost(hand, "ipopt-ms"), 1000 * ExpectedSolveCost(hand, "boxddp") / 40 * 5);
  EXPECT_GT(ExpectedSolveCost(chamber, "ipopt-ms"), 100 * ddp_chamber);
}

TEST(ExpectedCost, GrowsWithTheHorizonAndTheRunLength) {
  ProblemConfig c = ShippedProblemConfig("chamber-sine");
  const double n100 = ExpectedSolveCost(c, "boxddp");
  c.N *= 2;
  EXPECT_DOUBLE_EQ(ExpectedSolveCost(c, "boxddp"), 2 * n100);
  EXPECT_DOUBLE_EQ(ExpectedClosedLoopCost(c, "boxddp", 4.0), 2 * ExpectedClosedLoopCost(c, "boxddp", 2.0));
  EXPECT_LT(ExpectedClosedLoopCost(c, "pidf", 2.0), 1e-2 * ExpectedClosedLoopCost(c, "boxddp", 2.0));
}

TEST(WeightedEta, WeighsWhatIsLeftByItsCost) {
  // 10 s for 10 units done: 990 units left (one hand-40 Ipopt entry) take 990 s,
  // where a count of entries (1 of 2 left) would have said 10 s.
  EXPECT_DOUBLE_EQ(WeightedEtaSeconds(10.0, 10.0, 990.0), 990.0);
  EXPECT_DOUBLE_EQ(WeightedEtaSeconds(10.0, 0.0, 990.0), 0.0);  // nothing done yet: no estimate
  EXPECT_DOUBLE_EQ(WeightedEtaSeconds(10.0, 10.0, 0.0), 0.0);
}

}  // namespace
}  // namespace pneuma
