// What result lines carry for the reports: a closed-loop run's traces (thinned
// to stay small), its policy-timing histogram and joint states; an open-loop
// joint solve's angle and target.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/control/closed_loop.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/plant.h"
#include "pneuma/runners/studies/result_io.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

ClosedLoopTrace SyntheticTrace(size_t ticks, int actuators) {
  ClosedLoopTrace tr;
  tr.p_kPa.assign(actuators, {});
  tr.pdes_kPa.assign(actuators, {});
  tr.u.assign(actuators, {});
  for (size_t k = 0; k < ticks; ++k) {
    tr.t.push_back(0.005 * k);
    for (int a = 0; a < actuators; ++a) {
      tr.p_kPa[a].push_back(300.123456789 + a + std::sin(0.01 * k));
      tr.pdes_kPa[a].push_back(300.0 + a);
      tr.u[a].push_back(0.5 * std::cos(0.01 * k));
    }
    tr.compute_ms.push_back(0.05 * (1 + k % 7));
  }
  return tr;
}

TEST(ClosedLoopLine, ShortRunKeepsEveryTick) {
  const ClosedLoopTrace tr = SyntheticTrace(400, 1);
  const nlohmann::json j = ClosedLoopToJson(ClosedLoopMetrics{}, tr, false, 0.25);
  EXPECT_EQ(j["trace_every"], 1);
  ASSERT_EQ(j["p"].size(), 400u);
  EXPECT_EQ(j["t"].size(), 400u);
  EXPECT_EQ(j["u"].size(), 400u);
  EXPECT_NEAR(j["p"][0].get<double>(), 300.123, 1e-3);  // rounded to 6 significant digits
  EXPECT_DOUBLE_EQ(j["pdes"][0].get<double>(), 300.0);
  EXPECT_DOUBLE_EQ(j["settle_s"].get<double>(), 0.25);
  EXPECT_TRUE(j["metrics"].contains("rmse_kPa"));
  EXPECT_FALSE(j.contains("theta"));
}

TEST(ClosedLoopLine, LongRunIsThinnedBelowTheBudget) {
  const ClosedLoopTrace tr = SyntheticTrace(12000, 4);  // 60 s at 200 Hz, 4 actuators
  const nlohmann::json j = ClosedLoopToJson(ClosedLoopMetrics{}, tr, false, 0.25);
  const int every = j["trace_every"];
  EXPECT_GT(every, 1);
  EXPECT_EQ(j["t"].size(), (12000u + every - 1) / every);
  ASSERT_EQ(j["p"][0].size(), 4u);  // a list of channels per kept tick
  EXPECT_DOUBLE_EQ(j["t"][1].get<double>(), 0.005 * every);
  EXPECT_LT(j.dump().size(), 200000u);
}

TEST(ClosedLoopLine, HistogramCountsEveryPlan) {
  const ClosedLoopTrace tr = SyntheticTrace(1000, 1);
  const nlohmann::json h = ClosedLoopToJson(ClosedLoopMetrics{}, tr, false, 0)["compute_ms_histogram"];
  ASSERT_EQ(h["edges_ms"].size(), h["counts"].size() + 1);
  long total = 0;
  for (const auto& c : h["counts"]) total += c.get<long>();
  EXPECT_EQ(total, 1000);
  EXPECT_EQ(h["plans"], 1000);
  for (size_t i = 1; i < h["edges_ms"].size(); ++i)
    EXPECT_GT(h["edges_ms"][i].get<double>(), h["edges_ms"][i - 1].get<double>());
  EXPECT_LE(h["edges_ms"].front().get<double>(), 0.05);  // the fastest plan is inside the bins
  EXPECT_GE(h["edges_ms"].back().get<double>(), 0.35);   // and the slowest
}

TEST(ClosedLoopLine, JointRunCarriesItsAngleAndTarget) {
  ProblemConfig cfg = ShippedProblemConfig("joint-1dof");
  MpcController mpc(cfg, MakeSolver("boxddp"), MpcSettings{});
  auto plant = MakeModelPlant(cfg);
  ClosedLoopOptions o;
  o.duration_s = 0.2;
  o.settle_s = 0.05;
  o.latency = LatencyModel::Parse("0");
  ClosedLoopTrace tr;
  const ClosedLoopMetrics m = RunClosedLoop(mpc, *plant, o, &tr);
  const size_t ticks = tr.t.size();
  ASSERT_EQ(tr.theta_rad.size(), 1u);
  EXPECT_EQ(tr.theta_rad[0].size(), ticks);
  EXPECT_EQ(tr.compute_ms.size(), ticks);  // zero latency: one plan per tick
  const nlohmann::json j = ClosedLoopToJson(m, tr, true, o.settle_s);
  ASSERT_EQ(j["theta"].size(), ticks);
  ASSERT_EQ(j["theta_des"].size(), ticks);
  EXPECT_TRUE(j["metrics"].contains("angle_rmse_rad"));
  EXPECT_FALSE(j["metrics"].contains("rmse_kPa"));
  // The target is the problem's angle reference at each tick's time.
  for (size_t k = 0; k < ticks; k += 10) {
    double th = 0, th_des = 0;
    PlantSample s;
    s.t = tr.t[k];
    mpc.Angle(0, s, th, th_des);
    EXPECT_NEAR(j["theta_des"][k].get<double>(), th_des, 1e-5 * (1 + std::abs(th_des))) << "tick " << k;
  }
}

TEST(OpenLoopLine, JointSolveCarriesItsAngleAndTarget) {
  ProblemConfig cfg = ShippedProblemConfig("joint-1dof");
  const Problem p = BuildProblem(cfg);
  auto solver = MakeSolver("boxddp");
  solver->Set("max_iterations", "3");
  solver->Setup(p);
  const SolveResult r = solver->Solve(p);
  const nlohmann::json j = ResultToJson(p, *solver, r);
  ASSERT_EQ(j["theta"].size(), static_cast<size_t>(p.N + 1));
  ASSERT_EQ(j["theta_des"].size(), static_cast<size_t>(p.N + 1));
  EXPECT_DOUBLE_EQ(j["theta"][0].get<double>(), p.x0[0]);
  for (int k = 0; k <= p.N; k += 7)
    EXPECT_DOUBLE_EQ(j["theta_des"][k].get<double>(), p.ref[static_cast<size_t>(k) * p.n_ref()]) << "node " << k;
  // Chamber problems carry no angle.
  const Problem chamber = BuildProblem(ShippedProblemConfig("chamber-sine"));
  auto s2 = MakeSolver("boxddp");
  s2->Set("max_iterations", "2");
  s2->Setup(chamber);
  EXPECT_FALSE(ResultToJson(chamber, *s2, s2->Solve(chamber)).contains("theta"));
}

}  // namespace
}  // namespace pneuma
