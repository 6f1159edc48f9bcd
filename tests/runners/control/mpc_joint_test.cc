// The joint (joint-1dof) deployed as the wire would: its state estimated from
// the two muscles' sensors (StateMap), closed loop against the planning model.
#include <gtest/gtest.h>

#include <cmath>

#include "pneuma/models/joint.h"
#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/plant.h"
#include "pneuma/runners/control/state_map.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

PlantSample JointSample(const JointParams& j, double th, double th_dot, double extra_volume) {
  PlantSample s;
  s.n_act = 2;
  s.p_c = 620e3;
  s.p_r = 101.325e3;
  for (int a = 0; a < 2; ++a) {
    JointChamberVolume(j, a, th, th_dot, s.v[a], s.v_dot[a]);
    s.v[a] += extra_volume;  // a tube on each muscle: the same on both
    s.p[a] = (200 + 100 * a) * 1e3;
  }
  return s;
}

TEST(StateMap, JointAngleAndRateFromTheMusclesVolumes) {
  const ProblemConfig cfg = ShippedProblemConfig("joint-1dof");
  const Problem p = BuildProblem(cfg);
  const auto map = StateMap::For(cfg, p);
  ASSERT_EQ(map->n_act(), 2);
  ASSERT_EQ(map->n_joints(), 1);
  const double w[2] = {0.3, -0.4}, bias[2] = {0.0, 0.01};
  double x[6] = {9, 9, 9, 9, 9, 9};
  const PlantSample s = JointSample(cfg.joint, 0.2, -1.5, 0.7e-6);
  map->ToState(s, w, bias, x);
  EXPECT_NEAR(x[0], 0.2, 1e-9);    // dead and tube volumes cancel in v1 - v2
  EXPECT_NEAR(x[1], -1.5, 1e-9);
  EXPECT_NEAR(x[2], 0.200, 1e-12);  // MPa
  EXPECT_NEAR(x[3], 0.300 - 0.01, 1e-12);
  EXPECT_EQ(x[4], 0.3);
  EXPECT_EQ(x[5], -0.4);
  EXPECT_NEAR(map->Angle(s, 0), 0.2, 1e-9);
  // A bad muscle: the angle (it needs both) and that pressure keep the last estimate.
  PlantSample bad = JointSample(cfg.joint, -0.1, 0.5, 0.0);
  bad.bad_mask = 2;
  map->ToState(bad, w, bias, x);
  EXPECT_NEAR(x[0], 0.2, 1e-9);
  EXPECT_NEAR(x[1], -1.5, 1e-9);
  EXPECT_NEAR(x[2], 0.200, 1e-12);
  EXPECT_NEAR(x[3], 0.290, 1e-12);
}

TEST(StateMap, ChamberBlocksKeepTheirLayout) {
  const ProblemConfig cfg = ShippedProblemConfig("hand-40");
  const Problem p = BuildProblem(cfg);
  const auto map = StateMap::For(cfg, p);
  ASSERT_EQ(map->n_act(), 40);
  EXPECT_EQ(map->n_joints(), 0);
  PlantSample s;
  double w[40], bias[40], x[80];
  for (int a = 0; a < 40; ++a) {
    s.p[a] = (150 + a) * 1e3;
    w[a] = 0.01 * a;
    bias[a] = 0;
  }
  map->ToState(s, w, bias, x);
  for (int a = 0; a < 40; ++a) {
    EXPECT_NEAR(x[2 * a], (150 + a) * 1e-3, 1e-12);
    EXPECT_EQ(x[2 * a + 1], w[a]);
  }
}

TEST(MpcJoint, DisturbanceEstimateIsRefusedForAnAngle) {
  MpcSettings ms;
  ms.disturbance_gain = 0.1;
  EXPECT_THROW(MpcController(ShippedProblemConfig("joint-1dof"), MakeSolver("boxddp"), ms), std::invalid_argument);
}

// Closed loop on the planning model (no mismatch): the estimate and the
// controller together must track the 0.3 rad, 1 Hz sine closely, planning
// inline and, as the real-time loop does, from the answered sample.
TEST(MpcJoint, TracksTheAngleOnThePlanningModel) {
  const ProblemConfig cfg = ShippedProblemConfig("joint-1dof");
  for (const bool after_reply : {false, true}) {
    MpcController c(cfg, MakeSolver("boxddp"), MpcSettings{});
    auto plant = MakeModelPlant(cfg);
    PlantSample s;
    double u[kMaxActuators];
    double sq = 0, worst = 0;
    int count = 0;
    const int ticks = static_cast<int>(std::lround(2.0 / cfg.dt));
    for (int k = 0; k < ticks; ++k) {
      plant->Sample(s);
      if (!after_reply) c.PlanNow(s);
      const ReplyOutcome r = c.Reply(s, 1000 + k, u);
      if (after_reply) {
        s.answered = true;
        for (int a = 0; a < 2; ++a) s.u_answered[a] = u[a];
        c.PlanNow(s);
      }
      if (k > 0) {
        EXPECT_EQ(r.flags & kReplySafe, 0) << "tick " << k;
      }
      for (int a = 0; a < 2; ++a) {
        EXPECT_GE(u[a], cfg.u_min);
        EXPECT_LE(u[a], cfg.u_max);
      }
      double th = 0, th_des = 0;
      c.Angle(0, s, th, th_des);
      if (s.t >= 0.5) {
        sq += (th - th_des) * (th - th_des);
        worst = std::max(worst, std::abs(th - th_des));
        ++count;
      }
      plant->Apply(u);
    }
    const double rmse = std::sqrt(sq / count);
    std::printf("joint-1dof on its planning model (%s): angle RMSE %.4f rad, max %.4f rad (reference amplitude 0.3)\n",
                after_reply ? "planned ahead from the answered sample" : "planned inline", rmse, worst);
    EXPECT_LT(rmse, 0.003);  // 1 % of the amplitude (measured 1e-4 rad max: no mismatch)
    EXPECT_TRUE(std::isnan(c.DesiredPressure(0, 1.0))) << "the joint tracks an angle, not pressures";
  }
}

}  // namespace
}  // namespace pneuma
