// The test-only planner fault schedule of `pneuma mpc --inject-planner-faults`:
// parsing with clear errors, and playing it against the controller's hook
// makes the plans fail exactly inside the windows.
#include "pneuma/runners/control/planner_faults.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <string>
#include <thread>

#include "pneuma/problems/registry.h"
#include "pneuma/runners/control/plant.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

std::string Error(const std::string& spec) {
  try {
    ParsePlannerFaults(spec);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(PlannerFaults, ParsesWindows) {
  const auto w = ParsePlannerFaults("throw@10+0.3,nan@20+1.5");
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0].kind, MpcController::Fault::kThrow);
  EXPECT_DOUBLE_EQ(w[0].start_s, 10);
  EXPECT_DOUBLE_EQ(w[0].length_s, 0.3);
  EXPECT_EQ(w[1].kind, MpcController::Fault::kNan);
  EXPECT_DOUBLE_EQ(w[1].start_s, 20);
  EXPECT_TRUE(ParsePlannerFaults("").empty());
}

TEST(PlannerFaults, BadSpecsNameTheItemAndTheFix) {
  EXPECT_NE(Error("boom@1+1").find("KIND must be throw or nan, got 'boom'"), std::string::npos);
  EXPECT_NE(Error("throw@1").find("expected KIND@START+LENGTH"), std::string::npos);
  EXPECT_NE(Error("throw@x+1").find("START must be a number of seconds, got 'x'"), std::string::npos);
  EXPECT_NE(Error("throw@1+0").find("LENGTH must be > 0"), std::string::npos);
  EXPECT_NE(Error("throw@-1+1").find("START must be >= 0"), std::string::npos);
  EXPECT_NE(Error("throw@5+2,nan@6+1").find("windows must be in order"), std::string::npos);
  EXPECT_NE(Error("throw@1+1,").find("--inject-planner-faults: ''"), std::string::npos);
}

TEST(PlannerFaults, PlansFailInsideTheWindowsOnly) {
  const ProblemConfig cfg = ShippedProblemConfig("chamber-sine");
  MpcController mpc(cfg, MakeSolver("boxddp"), MpcSettings{});
  auto plant = MakeModelPlant(cfg);
  PlantSample s;
  plant->Sample(s);
  auto windows = ParsePlannerFaults("throw@0.05+0.1,nan@0.25+0.1");
  std::atomic<bool> stop{false};
  std::thread player([&] { PlayPlannerFaults(mpc, windows, stop); });
  player.join();
  // Played: both windows recorded in order, no fault left set.
  ASSERT_GT(windows[0].began_ns, 0u);
  EXPECT_GE(windows[0].ended_ns - windows[0].began_ns, 90000000u);
  EXPECT_GT(windows[1].began_ns, windows[0].ended_ns);
  mpc.PlanNow(s);
  EXPECT_EQ(mpc.planner_stats().failures, 0u);
  // Each kind makes a plan fail while set.
  for (auto kind : {MpcController::Fault::kThrow, MpcController::Fault::kNan}) {
    mpc.InjectPlannerFault(kind);
    mpc.PlanNow(s);
    mpc.InjectPlannerFault(MpcController::Fault::kNone);
  }
  EXPECT_EQ(mpc.planner_stats().failures, 2u);
  const auto j = PlannerFaultsJson(windows);
  EXPECT_EQ(j[0]["kind"], "throw");
  EXPECT_EQ(j[1]["kind"], "nan");
}

TEST(PlannerFaults, StopEndsThePlayAndClearsTheFault) {
  const ProblemConfig cfg = ShippedProblemConfig("chamber-sine");
  MpcController mpc(cfg, MakeSolver("boxddp"), MpcSettings{});
  auto windows = ParsePlannerFaults("throw@0+100");
  std::atomic<bool> stop{false};
  auto plant = MakeModelPlant(cfg);
  PlantSample s;
  plant->Sample(s);
  std::thread player([&] { PlayPlannerFaults(mpc, windows, stop); });
  // Inside the window once a plan fails. (Not by polling windows[0].began_ns:
  // the player writes it unsynchronized, a data race until the join.)
  while (mpc.planner_stats().failures == 0) mpc.PlanNow(s);
  stop = true;
  player.join();
  EXPECT_GT(windows[0].began_ns, 0u);
  const uint64_t failures = mpc.planner_stats().failures;
  mpc.PlanNow(s);
  EXPECT_EQ(mpc.planner_stats().failures, failures) << "the fault is cleared on stop";
}

}  // namespace
}  // namespace pneuma
