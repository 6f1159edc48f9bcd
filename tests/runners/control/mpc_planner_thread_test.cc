// The MPC controller's asynchronous planner thread beside its reply path,
// in-process: the pairing `pneuma mpc` runs (Offer + Reply on the receive
// thread, Plan on the planner's), with a Reset in the middle as a new HELLO
// does. scripts/ci_sanitize.sh runs it under ThreadSanitizer, which checks
// that the triple buffers and atomics hand samples and policies over without
// a data race; the asserts below hold on every build. No timing asserts: the
// waits for a first plan are liveness bounds only.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "pneuma/problems/registry.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/plant.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

uint64_t NowNs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::steady_clock::now().time_since_epoch())
                                   .count());
}

struct Replies {
  long ticks = 0, planned = 0, out_of_bounds = 0;
};

// One receive-thread tick: sample, hand it to the planner, reply, apply.
bool Tick(MpcController& mpc, Plant& plant, Replies& run) {
  PlantSample s;
  plant.Sample(s);
  s.seq = static_cast<uint32_t>(run.ticks);
  s.received_ns = NowNs();
  mpc.Offer(s);
  double u = 0;
  const ReplyOutcome r = mpc.Reply(s, NowNs(), &u);
  const bool planned = !(r.flags & kReplySafe);
  if (!std::isfinite(u) || u < -2.0 || u > 2.0 || (!planned && u != -1.0)) ++run.out_of_bounds;
  run.planned += planned;
  ++run.ticks;
  plant.Apply(&u);
  return planned;
}

// Ticks (pausing so the planner gets the CPU) until a planned reply, for at
// most 120 s of wall time: a liveness bound, generous for sanitizer builds.
bool TickUntilPlanned(MpcController& mpc, Plant& plant, Replies& run) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (std::chrono::steady_clock::now() < deadline) {
    if (Tick(mpc, plant, run)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

TEST(MpcPlannerThread, OfferAndReplyBesideThePlannerThreadAcrossAReset) {
  const ProblemConfig cfg = ShippedProblemConfig("chamber-sine");
  MpcController mpc(cfg, MakeSolver("boxddp"), MpcSettings{});
  auto plant = MakeModelPlant(cfg);
  Replies run;
  mpc.StartPlanner();
  ASSERT_TRUE(TickUntilPlanned(mpc, *plant, run)) << "the planner thread never published a policy";
  // Replies while the planner keeps re-planning from the newest sample.
  for (int k = 0; k < 200; ++k) {
    Tick(mpc, *plant, run);
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  // A new run (as a driver restart's HELLO): a fresh plant from t = 0.
  mpc.Reset();
  plant = MakeModelPlant(cfg);
  ASSERT_TRUE(TickUntilPlanned(mpc, *plant, run)) << "no policy after the reset";
  for (int k = 0; k < 100; ++k) Tick(mpc, *plant, run);
  mpc.StopPlanner();
  const PlannerStats st = mpc.planner_stats();
  std::printf("planner thread: %lu ticks, %lu planned replies, %lu plans, %lu failures\n",
              static_cast<unsigned long>(run.ticks), static_cast<unsigned long>(run.planned),
              static_cast<unsigned long>(st.plans), static_cast<unsigned long>(st.failures));
  EXPECT_EQ(run.out_of_bounds, 0) << "every command is finite and within [-2, 2] V, the safe value when flagged";
  EXPECT_GE(st.plans, 2u);
  // Stopped means stopped: no plan lands after StopPlanner returned.
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(mpc.planner_stats().plans, st.plans);
  // Restartable: a second planner thread on the same controller plans again.
  mpc.StartPlanner();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (mpc.planner_stats().plans == st.plans && std::chrono::steady_clock::now() < deadline) {
    Tick(mpc, *plant, run);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  mpc.StopPlanner();
  EXPECT_GT(mpc.planner_stats().plans, st.plans);
  EXPECT_EQ(run.out_of_bounds, 0);
}

}  // namespace
}  // namespace pneuma
