// Receding-horizon MPC in simulated time against the planning model: it
// tracks, beats the PIDF baseline, anticipates reference steps, survives
// planner faults, and its policy buffer hands over whole policies.
#include <gtest/gtest.h>

#include <thread>

#include "pneuma/problems/registry.h"
#include "pneuma/runners/control/closed_loop.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/pidf_controller.h"
#include "pneuma/runners/control/rig_plant.h"
#include "pneuma/runners/control/triple_buffer.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

ClosedLoopMetrics Simulate(Controller& c, const ProblemConfig& cfg, double duration, LatencyModel latency,
                      ClosedLoopTrace* trace = nullptr) {
  auto plant = MakeModelPlant(cfg);
  ClosedLoopOptions o;
  o.duration_s = duration;
  o.latency = latency;
  return RunClosedLoop(c, *plant, o, trace);
}

TEST(MpcClosedLoop, TracksSineAndBeatsPidf) {
  const ProblemConfig cfg = ShippedProblemConfig("chamber-sine");
  MpcController mpc(cfg, MakeSolver("boxddp"), MpcSettings{});
  PidfController pidf(cfg, PidfGains{});
  const auto m = Simulate(mpc, cfg, 2.0, LatencyModel::Parse("measured"));
  const auto b = Simulate(pidf, cfg, 2.0, LatencyModel::Parse("0"));
  std::printf("chamber-sine, planning-model plant: MPC rmse %.2f kPa (max %.1f), PIDF rmse %.2f kPa (max %.1f)\n",
              m.rmse_kPa, m.max_error_kPa, b.rmse_kPa, b.max_error_kPa);
  // Without model mismatch the MPC tracks a 2 Hz, 150 kPa sine to within a few kPa.
  EXPECT_LT(m.rmse_kPa, 5.0);
  EXPECT_LT(m.rmse_kPa, 0.5 * b.rmse_kPa);
  EXPECT_LE(m.safe_replies, 1) << "only the first reply (before any plan) may be safe";
}

TEST(MpcClosedLoop, AnticipatesSteps) {
  // Levels held 1 s, so the PIDF has settled before each demanded change.
  ProblemConfig cfg = ShippedProblemConfig("chamber-sine");
  cfg.reference.kind = ReferenceKind::kLevels;
  cfg.reference.times_s = {0, 1, 2, 3};
  cfg.reference.levels = {200, 450, 250, 400};
  MpcController mpc(cfg, MakeSolver("boxddp"), MpcSettings{});
  PidfController pidf(cfg, PidfGains{});
  ClosedLoopTrace tm, tp;
  Simulate(mpc, cfg, 3.5, LatencyModel::Parse("measured"), &tm);
  Simulate(pidf, cfg, 3.5, LatencyModel::Parse("0"), &tp);
  const double lead_mpc = MeanAnticipationMs(tm, 0), lead_pidf = MeanAnticipationMs(tp, 0);
  std::printf("step anticipation: MPC %.1f ms before the step, PIDF %.1f ms\n", lead_mpc, lead_pidf);
  EXPECT_GT(lead_mpc, 4.0);    // moves at least one tick (5 ms) before the demanded change
  EXPECT_LE(lead_pidf, 0.0);   // the PIDF only reacts (at the step at the earliest)
}

TEST(MpcClosedLoop, PlannerFaultsKeepTheLastPolicyThenVent) {
  const ProblemConfig cfg = ShippedProblemConfig("chamber-sine");
  MpcController mpc(cfg, MakeSolver("boxddp"), MpcSettings{});
  auto plant = MakeModelPlant(cfg);
  PlantSample s;
  double u = 0;
  plant->Sample(s);
  mpc.PlanNow(s);
  EXPECT_EQ(mpc.Reply(s, 0, &u).flags, 0);
  mpc.InjectPlannerFault(MpcController::Fault::kThrow);
  // The horizon is 0.5 s: within it the last good policy still answers...
  s.t = 0.3;
  mpc.PlanNow(s);
  EXPECT_EQ(mpc.Reply(s, 0, &u).flags, 0);
  // ...past it the commands go to the safe value, flagged.
  s.t = 0.6;
  mpc.PlanNow(s);
  const ReplyOutcome r = mpc.Reply(s, 0, &u);
  EXPECT_EQ(u, -1.0);
  EXPECT_EQ(r.flags, kReplySafe | kReplyPastHorizon);
  EXPECT_EQ(mpc.planner_stats().failures, 2u);
  mpc.InjectPlannerFault(MpcController::Fault::kNan);
  mpc.PlanNow(s);
  EXPECT_EQ(mpc.planner_stats().failures, 3u);
  mpc.InjectPlannerFault(MpcController::Fault::kNone);
  mpc.PlanNow(s);
  EXPECT_EQ(mpc.Reply(s, 0, &u).flags, 0);
}

TEST(MpcClosedLoop, BadSensorsGetTheSafeValue) {
  const ProblemConfig cfg = ShippedProblemConfig("hand-40");
  MpcController mpc(cfg, MakeSolver("boxddp"), MpcSettings{});
  auto plant = MakeModelPlant(cfg);
  PlantSample s;
  plant->Sample(s);
  mpc.PlanNow(s);
  s.bad_mask = (1ull << 3) | (1ull << 17);
  std::vector<double> u(40);
  const ReplyOutcome r = mpc.Reply(s, 0, u.data());
  EXPECT_EQ(r.flags & kReplySafe, kReplySafe);
  for (int a = 0; a < 40; ++a) {
    if (a == 3 || a == 17) {
      EXPECT_EQ(u[a], -1.0);
    } else {
      EXPECT_GE(u[a], -2.0);
    }
  }
}

TEST(TripleBuffer, ReaderAlwaysSeesAWholeValue) {
  // The writer publishes arrays whose entries are all equal; a torn read
  // would show mixed entries.
  TripleBuffer<std::array<long, 64>> buf;
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    for (long v = 1; v < 200000; ++v) {
      buf.WriteSlot().fill(v);
      buf.Publish();
    }
    stop = true;
  });
  long last = 0, torn = 0, backwards = 0;
  while (!stop) {
    const auto& a = buf.Read();
    for (long x : a) torn += (x != a[0]);
    backwards += (a[0] < last);
    last = a[0];
  }
  writer.join();
  EXPECT_EQ(torn, 0);
  EXPECT_EQ(backwards, 0);
  EXPECT_EQ(buf.Read()[0], 199999);
}

}  // namespace
}  // namespace pneuma

namespace pneuma {
namespace {

RigConfig OneChamberRig() {
  RigConfig rc;
  rc.n_act = 1;
  rc.mode = RigMode::kChamber;
  rc.seed = 7;
  return rc;
}

TEST(MpcOnRig, LockstepTracksSineBetterThanPidf) {
  // The planner uses the parametric model; the rig is the thin-plate chamber
  // with spool lag, tube, sensor noise and a sagging compressor: real mismatch.
  const ProblemConfig cfg = ShippedProblemConfig("chamber-sine");
  MpcController mpc(cfg, MakeSolver("boxddp"), MpcSettings{});
  PidfController pidf(cfg, PidfGains{});
  auto rig_m = MakeRigPlant(OneChamberRig());
  auto rig_p = MakeRigPlant(OneChamberRig());
  ClosedLoopOptions o;
  o.duration_s = 3.0;
  o.latency = LatencyModel::Parse("0");
  const auto m = RunClosedLoop(mpc, *rig_m, o);
  const auto b = RunClosedLoop(pidf, *rig_p, o);
  std::printf("chamber-sine on the simulated rig (lockstep): MPC rmse %.2f kPa (max %.1f), PIDF %.2f kPa (max %.1f)\n",
              m.rmse_kPa, m.max_error_kPa, b.rmse_kPa, b.max_error_kPa);
  EXPECT_EQ(m.plant, "simulated_rig");
  // Measured 2.2 kPa; the bound leaves room for the 0.5 kPa sensor noise and
  // seed-to-seed variation while staying far below the 150 kPa amplitude.
  EXPECT_LT(m.rmse_kPa, 5.0);
  EXPECT_LT(m.rmse_kPa, 0.6 * b.rmse_kPa);
}

TEST(MpcOnRig, PlanAheadCompensatesTheAsynchronousPlannersTick) {
  // The real-time loop's planner sees a state only after it was answered, so
  // its policy is first used one tick later (a 5 ms policy delay). Planning
  // from the state predicted under the command just sent must take most of
  // that delay's cost back: two moving, leaking muscles on one joint (the
  // hand's setting), lockstep in simulated time with the delay injected.
  ProblemConfig cfg = ShippedProblemConfig("hand-40");
  cfg.hand_config.n_act = 2;
  RigConfig rc;
  rc.n_act = 2;
  rc.mode = RigMode::kHand;
  rc.seed = 3;
  auto run = [&](bool plan_ahead, const char* latency) {
    MpcSettings ms;
    ms.plan_ahead = plan_ahead;
    MpcController mpc(cfg, MakeSolver("boxddp"), ms);
    auto rig = MakeRigPlant(rc);
    ClosedLoopOptions o;
    o.duration_s = 4.0;
    o.latency = LatencyModel::Parse(latency);
    return RunClosedLoop(mpc, *rig, o).rmse_kPa;
  };
  const double inline_plan = run(true, "0");  // planned before the reply: no delay, nothing to predict
  const double ahead = run(true, "5"), behind = run(false, "5");
  std::printf("hand (2 muscles) on the rig, RMSE: planned inline %.2f kPa; one-tick policy delay: plan ahead %.2f kPa, "
              "from the answered sample %.2f kPa\n", inline_plan, ahead, behind);
  EXPECT_LT(ahead, 0.8 * behind);
  EXPECT_LT(ahead, 1.5 * inline_plan);
}

}  // namespace
}  // namespace pneuma
