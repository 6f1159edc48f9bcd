// No heap allocation in the MPC planner update (x0, inputs and reference
// window from the sample, warm start, solve, policy publish) or in the reply
// path (policy evaluation, clamping), after the first plans, for the block
// and the stacked hand and a single chamber; and none in the PIDF reply.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "pneuma/problems/registry.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/pidf_controller.h"
#include "pneuma/runners/control/plant.h"
#include "pneuma/runners/control/streamed_reference.h"
#include "pneuma/solvers/registry.h"
#include "tests/support/malloc_counter.h"

namespace pneuma {
namespace {

struct Counts {
  long plan = 0, reply = 0;
};

// Runs the controller in closed loop with the planning model; counts the
// allocations of every PlanNow and Reply after `warmup` ticks. Plans before
// the reply (inline) or, as the asynchronous planner, after it from the
// answered sample (plan ahead).
Counts CountOverTicks(Controller& c, Plant& plant, int warmup, int ticks, bool after_reply) {
  PlantSample s;
  double u[kMaxActuators];
  Counts n;
  for (int t = 0; t < warmup + ticks; ++t) {
    plant.Sample(s);
    const bool armed = t >= warmup;
    long plan = after_reply ? 0 : test::CountAllocations([&] { c.PlanNow(s); });
    const long reply = test::CountAllocations([&] { c.Reply(s, 1000 + t, u); });
    if (after_reply) {
      s.answered = true;
      for (int a = 0; a < c.n_act(); ++a) s.u_answered[a] = u[a];
      plan = test::CountAllocations([&] { c.PlanNow(s); });
    }
    if (armed) {
      n.plan += plan;
      n.reply += reply;
    }
    plant.Apply(u);
  }
  return n;
}

TEST(MpcNoAlloc, PlannerUpdateAndReplyAllocateNothing) {
  if (!test::kMallocCounterActive) GTEST_SKIP() << "malloc is owned by the sanitizer runtime";
  ASSERT_TRUE(test::MallocCounterWorks()) << "malloc interposition is not active";
  struct Case {
    const char* problem;
    const char* solver;
    const char* separable;
  };
  for (const Case& k : {Case{"chamber-sine", "boxddp", "blocks"}, Case{"chamber-sine", "ilqg", "blocks"},
                        Case{"hand-40", "boxddp", "blocks"}, Case{"hand-40", "boxddp", "stacked"}}) {
    const ProblemConfig cfg = ShippedProblemConfig(k.problem);
    auto solver = MakeSolver(k.solver);
    solver->Set("separable", k.separable);
    MpcController c(cfg, std::move(solver), MpcSettings{});
    auto plant = MakeModelPlant(cfg);
    const int ticks = std::string(k.separable) == "stacked" ? 3 : 20;
    for (const bool after_reply : {false, true}) {
      const Counts n = CountOverTicks(c, *plant, 3, ticks, after_reply);
      const char* order = after_reply ? " (planned ahead from the answered sample)" : " (planned inline)";
      EXPECT_EQ(n.plan, 0) << k.problem << " " << k.solver << " " << k.separable << ": planner update" << order;
      EXPECT_EQ(n.reply, 0) << k.problem << " " << k.solver << " " << k.separable << ": reply path" << order;
    }
    EXPECT_GT(c.planner_stats().plans, 0u);
  }
}

TEST(MpcNoAlloc, PidfReplyAllocatesNothing) {
  if (!test::kMallocCounterActive) GTEST_SKIP() << "malloc is owned by the sanitizer runtime";
  const ProblemConfig cfg = ShippedProblemConfig("hand-40");
  PidfController c(cfg, PidfGains{});
  auto plant = MakeModelPlant(cfg);
  const Counts n = CountOverTicks(c, *plant, 3, 50, false);
  EXPECT_EQ(n.plan + n.reply, 0);
}


// A commander's REFERENCE applied (the receiving thread) and sampled at
// every node (planner) and in the metrics (reply thread): no allocation,
// the biggest REFERENCE included.
TEST(MpcNoAlloc, StreamedReferenceApplyAndSamplingAllocateNothing) {
  if (!test::kMallocCounterActive) GTEST_SKIP() << "malloc is owned by the sanitizer runtime";
  const ProblemConfig cfg = ShippedProblemConfig("chamber-sine");
  MpcController c(cfg, MakeSolver("boxddp"), MpcSettings{});
  ReferenceStream stream(c.n_act(), TorqueMapping{});
  c.UseStream(&stream);
  auto m = std::make_unique<ReferenceMessage>();
  m->header.n_act = 1;
  m->dt = 0.001;
  for (int points : {1, kMaxReferencePoints, kMaxReferencePoints, 2}) {
    m->n_points = static_cast<std::uint16_t>(points);
    m->t_start = 0.5 * points * 1e-3;
    for (int k = 0; k < points; ++k) m->values[k] = 2e5 + 50.0 * k;
    EXPECT_EQ(test::CountAllocations([&] { stream.Apply(*m, 0.1, true, 1e5, 6e5); }), 0) << points;
  }
  auto plant = MakeModelPlant(cfg);
  const Counts n = CountOverTicks(c, *plant, 3, 20, true);
  EXPECT_EQ(n.plan, 0);
  EXPECT_EQ(n.reply, 0);
  double p_des = 0;
  EXPECT_EQ(test::CountAllocations([&] { p_des = c.DesiredPressure(0, 0.3); }), 0);
  EXPECT_TRUE(std::isfinite(p_des));
}

}  // namespace
}  // namespace pneuma
