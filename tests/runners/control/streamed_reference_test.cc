// The commander's target store (docs/reference-channel.md): interpolation,
// the splice at t_start, hold before and after, torque mode through the
// joint model, and the MPC and PIDF sampling it in place of the problem's
// references once a REFERENCE has been applied.
#include "pneuma/runners/control/streamed_reference.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include "pneuma/problems/registry.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/pidf_controller.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

std::unique_ptr<ReferenceMessage> Points(int n_act, double t_start, double dt, std::initializer_list<double> v) {
  auto m = std::make_unique<ReferenceMessage>();
  m->header.n_act = static_cast<std::uint16_t>(n_act);
  m->t_start = t_start;
  m->dt = dt;
  m->n_points = static_cast<std::uint16_t>(v.size() / n_act);
  int i = 0;
  for (double x : v) m->values[i++] = x;
  return m;
}

TEST(StreamedReference, InterpolatesHoldsBeforeAndAfter) {
  ReferenceStream s(1, TorqueMapping{});
  EXPECT_FALSE(s.ForPlanner().active());
  s.Apply(*Points(1, 1.0, 0.5, {2e5, 3e5, 5e5}), 0.0, false, 0, 0);
  const StreamedTarget& t = s.ForPlanner();
  ASSERT_TRUE(t.active());
  EXPECT_DOUBLE_EQ(t.At(0, 0.2), 2e5);    // before t_start: the first point
  EXPECT_DOUBLE_EQ(t.At(0, 1.0), 2e5);
  EXPECT_DOUBLE_EQ(t.At(0, 1.25), 2.5e5);  // linear
  EXPECT_DOUBLE_EQ(t.At(0, 1.75), 4e5);
  EXPECT_DOUBLE_EQ(t.At(0, 2.0), 5e5);
  EXPECT_DOUBLE_EQ(t.At(0, 9.0), 5e5);    // held after the last
  EXPECT_DOUBLE_EQ(s.ForReplies().At(0, 1.25), 2.5e5);  // both readers see it
}

TEST(StreamedReference, SpliceKeepsTheOldTargetBeforeTStart) {
  ReferenceStream s(2, TorqueMapping{});
  s.Apply(*Points(2, 0.0, 1.0, {1e5, 2e5, 3e5, 4e5, 5e5, 6e5}), 0.0, false, 0, 0);
  s.Apply(*Points(2, 1.5, 1.0, {9e5, 8e5}), 0.2, false, 0, 0);
  const StreamedTarget& t = s.ForPlanner();
  EXPECT_DOUBLE_EQ(t.At(0, 0.5), 2e5);     // old, interpolated
  EXPECT_DOUBLE_EQ(t.At(1, 1.25), 4.5e5);  // old: 4e5 + 0.25 * (6e5 - 4e5)
  EXPECT_NEAR(t.At(0, 1.4999), 3e5 + 0.4999 * 2e5, 1.0);
  EXPECT_DOUBLE_EQ(t.At(0, 1.5), 9e5);     // new from t_start on
  EXPECT_DOUBLE_EQ(t.At(1, 7.0), 8e5);     // the old points after t_start are gone
  EXPECT_EQ(s.applied(), 2u);
}

TEST(StreamedReference, OldKnotsBehindThePlantTimeAreTrimmed) {
  ReferenceStream s(1, TorqueMapping{});
  auto m = Points(1, 0.0, 0.001, {});
  m->n_points = kMaxReferencePoints;
  for (int k = 0; k < kMaxReferencePoints; ++k) m->values[k] = 1e5 + k;
  // Each REFERENCE extends the last; the kept prefix stays bounded because
  // knots more than a second behind the plant time go.
  for (int r = 0; r < 20; ++r) {
    m->t_start = r * 4.0;
    s.Apply(*m, r * 4.0, false, 0, 0);
  }
  EXPECT_LE(s.ForPlanner().knots(), kMaxTargetKnots);
  EXPECT_EQ(s.prefix_cuts(), 0u);
  EXPECT_DOUBLE_EQ(s.ForPlanner().At(0, 76.0 + 0.5), 1e5 + 500);
}

TEST(StreamedReference, TorqueModeMapsThroughTheJointModelAndClamps) {
  const JointParams joint = ShippedProblemConfig("joint-1dof").joint;  // the one home of A and r_p
  ReferenceStream s(2, TorqueMapping{joint.area, joint.r_p});
  auto m = Points(2, 0.0, 1.0, {0.1, 4e5});
  m->mode = kReferenceModeTorque;
  s.Apply(*m, 0.0, true, 1e5, 7e5);
  const double d = 0.1 / (2 * joint.area * joint.r_p);
  const StreamedTarget& t = s.ForPlanner();
  EXPECT_NEAR(t.At(0, 0.0), 4e5 + d, 1e-6);
  EXPECT_NEAR(t.At(1, 0.0), 4e5 - d, 1e-6);
  // The torque it makes: r_p A (p_1 - p_2) = tau.
  EXPECT_NEAR(joint.r_p * joint.area * (t.At(0, 0.0) - t.At(1, 0.0)), 0.1, 1e-9);
  auto big = Points(2, 0.0, 1.0, {50.0, 4e5});
  big->mode = kReferenceModeTorque;
  s.Apply(*big, 0.0, true, 1e5, 7e5);
  EXPECT_DOUBLE_EQ(s.ForPlanner().At(0, 0.0), 7e5);  // clamped to p_c
  EXPECT_DOUBLE_EQ(s.ForPlanner().At(1, 0.0), 1e5);  // and to p_r
}

PlantSample Sample(double t, double p) {
  PlantSample s;
  s.t = t;
  s.n_act = 1;
  s.p_c = 620e3;
  s.p_r = 101.325e3;
  s.p[0] = p;
  s.v[0] = 3e-6;
  return s;
}

TEST(StreamedReference, MpcSamplesTheStreamAtEveryNodeOnceApplied) {
  const ProblemConfig cfg = ShippedProblemConfig("chamber-sine");
  MpcController c(cfg, MakeSolver("boxddp"), MpcSettings{});
  ReferenceStream stream(1, TorqueMapping{});
  ASSERT_EQ(c.StreamRefusal(), "");
  c.UseStream(&stream);
  const double file_ref = c.DesiredPressure(0, 0.3);
  c.PlanNow(Sample(0.3, 2e5));
  const Problem& p = c.problem();
  const int nr = p.n_ref(), ch = p.pressure_ref_index[0];
  EXPECT_NEAR(p.ref[ch], file_ref * 1e-6, 1e-12);  // before any REFERENCE: the file's
  // A ramp from 0.35 s: 150 kPa, then 450 kPa 0.1 s later.
  stream.Apply(*Points(1, 0.35, 0.1, {1.5e5, 4.5e5}), 0.3, true, 1e5, 6.2e5);
  c.PlanNow(Sample(0.31, 2e5));
  for (int k = 0; k <= p.N; ++k) {
    const double t = p.t0 + k * p.dt;
    const double want = t < 0.35 ? 1.5e5 : t >= 0.45 ? 4.5e5 : 1.5e5 + (t - 0.35) / 0.1 * 3e5;
    EXPECT_NEAR(p.ref[static_cast<size_t>(k) * nr + ch], want * 1e-6, 1e-9) << k;
    if (p.separable()) {
      EXPECT_NEAR(p.blocks[0].ref[static_cast<size_t>(k) * p.blocks[0].n_ref()], want * 1e-6, 1e-9);
    }
  }
  EXPECT_DOUBLE_EQ(c.DesiredPressure(0, 1.0), 4.5e5);
}

TEST(StreamedReference, PidfTracksTheStream) {
  const ProblemConfig cfg = ShippedProblemConfig("chamber-sine");
  PidfController c(cfg, PidfGains{});
  ReferenceStream stream(1, TorqueMapping{});
  EXPECT_EQ(c.StreamRefusal(), "");
  c.UseStream(&stream);
  stream.Apply(*Points(1, 0.0, 1.0, {5e5}), 0.0, true, 1e5, 6.2e5);
  EXPECT_DOUBLE_EQ(c.DesiredPressure(0, 3.0), 5e5);
  double u_low[kMaxActuators], u_high[kMaxActuators];
  c.Reply(Sample(0.01, 2e5), 0, u_low);
  c.Reset();
  stream.Apply(*Points(1, 0.0, 1.0, {1.2e5}), 0.0, true, 1e5, 6.2e5);
  c.Reply(Sample(0.01, 2e5), 0, u_high);
  EXPECT_GT(u_low[0], u_high[0]);  // a higher target opens the valve further
}

// A target change is a REFERENCE that moves what the controller was told
// by more than kTargetChangePa; the next window of the same future is not.
TEST(StreamedReference, RecordsWhichReferencesChangeTheTarget) {
  ReferenceStream stream(1, TorqueMapping{});
  stream.Apply(*Points(1, 0.0, 0.1, {2e5, 2e5, 2e5}), 0.0, false, 0, 0, 1000);  // the first: starts the stream
  stream.Apply(*Points(1, 0.1, 0.1, {2e5, 2e5, 2e5}), 0.1, false, 0, 0, 2000);  // the same future
  stream.Apply(*Points(1, 0.2, 0.1, {2e5 + 0.5 * kTargetChangePa, 2e5}), 0.2, false, 0, 0, 3000);
  stream.Apply(*Points(1, 0.3, 0.1, {4e5, 4e5}), 0.3, false, 0, 0, 4000);  // a jump
  stream.Apply(*Points(1, 0.9, 0.1, {1e5}), 0.4, false, 0, 0, 5000);       // beyond the old knots: no overlap
  AppliedReference r;
  const bool want[] = {false, false, false, true, false};
  for (int k = 1; k <= 5; ++k) {
    ASSERT_TRUE(stream.Applied(k, &r)) << k;
    EXPECT_EQ(r.stamp, static_cast<std::uint64_t>(k));
    EXPECT_EQ(r.wall_ns, 1000 * k);
    EXPECT_EQ(r.change, want[k - 1]) << k;
  }
  EXPECT_EQ(stream.changes(), 1u);
  EXPECT_EQ(stream.last_change(), 4u);
  EXPECT_FALSE(stream.Applied(6, &r));  // not applied yet
  for (int k = 0; k < static_cast<int>(ReferenceStream::kAppliedKept); ++k)
    stream.Apply(*Points(1, 0.0, 0.1, {1e5}), 0.0, false, 0, 0, 0);
  EXPECT_FALSE(stream.Applied(4, &r));  // overwritten in the ring
  EXPECT_FALSE(stream.torque_seen());
}

// The MPC's planner replans at once on a target change, from the last
// sample, without waiting for the next one; its commands then carry the
// new target's stamp, as the PIDF's do from the next reply.
TEST(StreamedReference, MpcReplansAtOnceOnATargetChange) {
  const ProblemConfig cfg = ShippedProblemConfig("chamber-sine");
  MpcController c(cfg, MakeSolver("boxddp"), MpcSettings{});
  ReferenceStream stream(1, TorqueMapping{});
  c.UseStream(&stream);
  stream.Apply(*Points(1, 0.0, 0.1, {2e5, 2e5, 2e5, 2e5, 2e5, 2e5, 2e5}), 0.0, true, 1e5, 6.2e5, 0);
  c.StartPlanner();
  PlantSample s = Sample(0.1, 2e5);
  s.answered = true;
  s.u_answered[0] = 0.0;
  c.Offer(s);
  auto wait_for = [&](auto done) {
    for (int i = 0; i < 20000 && !done(); ++i) std::this_thread::sleep_for(std::chrono::microseconds(500));
    return done();
  };
  ASSERT_TRUE(wait_for([&] { return c.planner_stats().plans >= 1; }));
  double u[kMaxActuators];
  EXPECT_EQ(c.Reply(Sample(0.105, 2e5), 0, u).reference_stamp, 1u);
  stream.Apply(*Points(1, 0.1, 0.1, {5e5, 5e5, 5e5, 5e5, 5e5}), 0.1, true, 1e5, 6.2e5, 0);  // a jump, no new sample
  ASSERT_TRUE(wait_for([&] { return c.planner_stats().target_change_plans >= 1; }));
  ASSERT_TRUE(wait_for([&] { return c.planner_stats().plans >= 2; }));
  const ReplyOutcome r = c.Reply(Sample(0.105, 2e5), 0, u);
  c.StopPlanner();
  EXPECT_EQ(r.reference_stamp, 2u);
  EXPECT_EQ(c.planner_stats().target_change_plans, 1u);  // once: the plan knows the change
  EXPECT_GT(u[0], 0.0);  // 500 kPa from 200: the valve opens at once
  PidfController pidf(cfg, PidfGains{});
  pidf.UseStream(&stream);
  EXPECT_EQ(pidf.Reply(Sample(0.105, 2e5), 0, u).reference_stamp, 2u);
}

TEST(StreamedReference, JointProblemIsRefused) {
  const ProblemConfig cfg = ShippedProblemConfig("joint-1dof");
  MpcController c(cfg, MakeSolver("boxddp"), MpcSettings{});
  EXPECT_NE(c.StreamRefusal().find("joint angle"), std::string::npos) << c.StreamRefusal();
}

}  // namespace
}  // namespace pneuma
