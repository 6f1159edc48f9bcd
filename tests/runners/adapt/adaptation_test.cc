// Online model adaptation (docs/adaptation.md): the rails one by one on
// synthetic data from the parametric model itself (so the right answer is
// known), then the planner's swap without allocation, then the closed loop
// against a plant whose constants differ from the planning model's.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <thread>

#include "pneuma/common/output_file.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/adapt/adapt_log.h"
#include "pneuma/runners/adapt/adaptation.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/plant.h"
#include "pneuma/solvers/registry.h"
#include "tests/support/malloc_counter.h"
#include "tests/support/temp_dir.h"

namespace pneuma {
namespace {

constexpr double kDt = 0.005, kPc = 620e3, kPr = 101.325e3, kV = 5e-6;

// The "true" plant of the synthetic tests: a slower valve (c7 -25 %) with a
// shifted zero (c2 +0.05 V) than the defaults the adapter starts from.
ParametricParams Mismatched() {
  ParametricParams p;
  p.c7 *= 0.75;
  p.c9 *= 0.75;
  p.c2 += 0.05;
  return p;
}

// Streams samples of a chamber with constants `plant` into the channel,
// polling the adapter every 100 rows. Commands: random levels held 50 ms
// (or `constant_u` when finite). p_des: p + offset_kpa (what the revert rail
// measures).
struct Stream {
  AdaptationChannel& ch;
  Adapter& ad;
  double t = 0, p = 3e5;
  std::mt19937 rng{7};
  void Run(const ParametricParams& plant, double seconds, double constant_u = NAN, double offset_kpa = 0) {
    std::uniform_real_distribution<double> level(-1.0, 1.0);
    double u = 0;
    const int n = static_cast<int>(std::lround(seconds / kDt));
    for (int k = 0; k < n; ++k) {
      if (k % 10 == 0) u = std::isfinite(constant_u) ? constant_u : level(rng);
      PlantSample s;
      s.t = t;
      s.n_act = 1;
      s.p_c = kPc;
      s.p_r = kPr;
      s.p[0] = p;
      s.v[0] = kV;
      const double p_des = p + offset_kpa * 1e3;
      ASSERT_TRUE(ch.Push(s, &u, &p_des));
      const ActuatorInputs in{kV, 0.0, kPc, kPr};
      p = ParametricExactStep(plant, p, u, in, kPc, kPr, kDt);
      t += kDt;
      if (k % 100 == 99) ad.Poll();
    }
    ad.Poll();
  }
};

AdaptSettings Settings() {
  AdaptSettings s;
  s.u_min = -2;
  s.u_max = 2;
  return s;
}

int Count(const Adapter& ad, AdaptOutcome o) {
  int n = 0;
  for (const AdaptCandidate& c : ad.history()) n += c.outcome == o;
  return n;
}

TEST(AdaptTrustRegion, ClampKeepsEveryConstantWithinItsRadius) {
  const ParametricParams cur;
  ParametricParams far = cur;
  far.c2 += 1.0;
  far.c7 *= 3.0;
  far.c8 = -0.9;
  far.c4 = 0.0;
  const sysid::ParametricTrustRegion tr;
  const ParametricParams c = sysid::ClampToTrustRegion(far, cur, tr);
  EXPECT_DOUBLE_EQ(c.c2, cur.c2 + tr.Radius(0, cur.c2));
  EXPECT_DOUBLE_EQ(c.c7, cur.c7 + tr.Radius(5, cur.c7));
  EXPECT_DOUBLE_EQ(c.c8, cur.c8 - tr.Radius(6, cur.c8));
  EXPECT_DOUBLE_EQ(c.c4, cur.c4 - tr.Radius(2, cur.c4));
  EXPECT_DOUBLE_EQ(c.c3, cur.c3);  // unchanged where the candidate was inside
}

// The refit on data from a plant far outside the trust region moves each
// constant at most its radius, and toward the plant.
TEST(AdaptTrustRegion, RefitStaysInsideAndMovesTowardThePlant) {
  ParametricParams plant;
  plant.c7 *= 0.5;
  plant.c9 *= 0.5;
  plant.c2 += 0.2;
  sysid::SysidLog log;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> level(-1.0, 1.0);
  double p = 3e5, u = 0;
  for (int k = 0; k < 2000; ++k) {
    if (k % 10 == 0) u = level(rng);
    log.Append(k * kDt, u, p, kV, 0.0, kPc, kPr);
    p = ParametricExactStep(plant, p, u, ActuatorInputs{kV, 0.0, kPc, kPr}, kPc, kPr, kDt);
  }
  const ParametricParams cur;
  const sysid::ParametricRefitSettings rs;
  const sysid::ParametricRefit fit = sysid::RefitParametric(log, 0, log.size(), cur, rs);
  const double cand[9] = {fit.params.c2, fit.params.c3, fit.params.c4, fit.params.c5, fit.params.c6,
                          fit.params.c7, fit.params.c8, fit.params.c9, fit.params.cg};
  const double now[9] = {cur.c2, cur.c3, cur.c4, cur.c5, cur.c6, cur.c7, cur.c8, cur.c9, cur.cg};
  for (int i = 0; i < 9; ++i) EXPECT_LE(std::abs(cand[i] - now[i]), rs.trust.Radius(i, now[i]) * (1 + 1e-12)) << i;
  EXPECT_GT(fit.params.c2, cur.c2);
  EXPECT_LT(fit.params.c7, cur.c7);
  EXPECT_GT(fit.condition, 1.0);
  EXPECT_TRUE(std::isfinite(fit.condition_regularized));
  EXPECT_LT(sysid::MultiStepRmsKpa(log, 0, log.size(), fit.params, 0.2),
            sysid::MultiStepRmsKpa(log, 0, log.size(), cur, 0.2));
}

// Mismatched data: the first refit is accepted and published to the channel.
TEST(Adapter, AcceptsABetterCandidateAndPublishesIt) {
  AdaptationChannel ch;
  Adapter ad(ch, {ParametricParams{}}, Settings());
  Stream st{ch, ad};
  st.Run(Mismatched(), 10.5);
  ASSERT_EQ(ad.history().size(), 1u);
  const AdaptCandidate& c = ad.history()[0];
  EXPECT_EQ(c.outcome, AdaptOutcome::kAccepted) << c.reason;
  EXPECT_LT(c.heldout_after_kpa, 0.95 * c.heldout_before_kpa);
  ASSERT_TRUE(ch.constants().HasFresh());
  const AdaptedConstants& set = ch.constants().Read();
  EXPECT_EQ(set.n_act, 1);
  EXPECT_DOUBLE_EQ(set.c[0].c7, ad.current(0).c7);
  EXPECT_LT(set.c[0].c7, ParametricParams{}.c7);
  EXPECT_EQ(ad.counts().swaps, 1u);
}

// The training part comes from another plant than the held-out slice, whose
// plant the current constants describe exactly: the candidate fits the
// training part and predicts the held-out slice worse, so it is rejected.
TEST(Adapter, RejectsACandidateThatPredictsTheHeldOutSliceWorse) {
  AdaptationChannel ch;
  Adapter ad(ch, {ParametricParams{}}, Settings());
  Stream st{ch, ad};
  st.Run(Mismatched(), 5.0);
  st.Run(ParametricParams{}, 5.5);
  ASSERT_EQ(ad.history().size(), 1u);
  const AdaptCandidate& c = ad.history()[0];
  EXPECT_EQ(c.outcome, AdaptOutcome::kRejected);
  EXPECT_NE(c.reason.find("not better"), std::string::npos) << c.reason;
  EXPECT_GE(c.heldout_after_kpa, 0.95 * c.heldout_before_kpa);
  EXPECT_FALSE(ch.constants().HasFresh());
  EXPECT_EQ(ad.counts().rejections, 1u);
}

// A constant command (a chamber resting at one level) determines nothing
// about the rate shape: never accepted, even from a mismatched plant.
TEST(Adapter, DegenerateDataIsNotAccepted) {
  AdaptationChannel ch;
  Adapter ad(ch, {ParametricParams{}}, Settings());
  Stream st{ch, ad};
  st.Run(Mismatched(), 21.0, /*constant_u=*/0.3);
  ASSERT_GE(ad.history().size(), 2u);
  for (const AdaptCandidate& c : ad.history()) {
    EXPECT_EQ(c.outcome, AdaptOutcome::kRejected);
    EXPECT_FALSE(c.reason.empty());
  }
  EXPECT_NE(ad.history()[0].reason.find("degenerate"), std::string::npos) << ad.history()[0].reason;
  EXPECT_FALSE(ch.constants().HasFresh());
  EXPECT_EQ(ad.counts().swaps, 0u);
}

// A swap after which tracking worsens (here: the target moves 20 kPa away
// from the pressure once the swap is made) while the plant is back to what
// the old constants describe (the swap fitted a passing change) is undone at
// the actuator's next turn, and the planner gets the old constants back.
TEST(Adapter, RevertsASwapAfterWhichTrackingWorsens) {
  AdaptationChannel ch;
  Adapter ad(ch, {ParametricParams{}}, Settings());
  Stream st{ch, ad};
  st.Run(Mismatched(), 10.5, NAN, 1.0);
  ASSERT_EQ(Count(ad, AdaptOutcome::kAccepted), 1);
  st.Run(ParametricParams{}, 5.0, NAN, 20.0);
  ASSERT_GE(ad.history().size(), 2u);
  const AdaptCandidate& r = ad.history()[1];
  EXPECT_EQ(r.outcome, AdaptOutcome::kReverted);
  EXPECT_GT(r.tracking_after_kpa, r.tracking_before_kpa);
  EXPECT_DOUBLE_EQ(ad.current(0).c7, ParametricParams{}.c7);
  const AdaptedConstants& set = ch.constants().Read();
  EXPECT_DOUBLE_EQ(set.c[0].c7, ParametricParams{}.c7);
  EXPECT_DOUBLE_EQ(set.c[0].c2, ParametricParams{}.c2);
  EXPECT_EQ(ad.counts().reverts, 1u);
  EXPECT_GE(r.heldout_after_kpa, r.heldout_before_kpa);  // the undone constants predicted no better
}

// Tracking worsens after a swap, but the plant is still the one the swap
// fitted (harder targets, not a worse model): the swap is kept, and said so.
TEST(Adapter, KeepsASwapWhenWorseTrackingIsNotTheModel) {
  AdaptationChannel ch;
  Adapter ad(ch, {ParametricParams{}}, Settings());
  Stream st{ch, ad};
  st.Run(Mismatched(), 10.5, NAN, 1.0);
  ASSERT_EQ(Count(ad, AdaptOutcome::kAccepted), 1);
  const double c7 = ad.current(0).c7;
  st.Run(Mismatched(), 5.0, NAN, 20.0);
  ASSERT_GE(ad.history().size(), 2u);
  EXPECT_EQ(ad.history()[1].outcome, AdaptOutcome::kKept) << ad.history()[1].reason;
  EXPECT_EQ(ad.counts().reverts, 0u);
  EXPECT_EQ(ad.counts().kept, 1u);
  EXPECT_NE(ad.current(0).c7, ParametricParams{}.c7);
  EXPECT_LE(ad.current(0).c7, c7);  // kept (and possibly refined further by the same turn's refit)
}

// Tracking that holds after a swap: no revert, and the next turn refits again.
TEST(Adapter, KeepsASwapWhenTrackingHolds) {
  AdaptationChannel ch;
  Adapter ad(ch, {ParametricParams{}}, Settings());
  Stream st{ch, ad};
  st.Run(Mismatched(), 15.5, NAN, 1.0);
  EXPECT_EQ(Count(ad, AdaptOutcome::kReverted), 0);
  EXPECT_EQ(ad.history().size(), 2u);
}

TEST(AdaptLog, RoundTripsTheLastAcceptedConstants) {
  pneuma_test::TempDir dir("adapt_log");
  AdaptCandidate a;
  a.t = 10;
  a.outcome = AdaptOutcome::kAccepted;
  a.params.c7 = 50.0;
  AdaptCandidate r = a;
  r.t = 15;
  r.outcome = AdaptOutcome::kRejected;
  r.params.c7 = 1.0;
  r.reason = "not better: a, b";
  const std::string path = dir.File("adapt.csv");
  AdaptLogWriter log(path, false);
  log.Append(a);
  log.Append(r);
  log.Commit();
  const AdaptedFromLog got = ReadAdaptedConstants(path, 0);
  EXPECT_DOUBLE_EQ(got.params.c7, 50.0);
  EXPECT_EQ(got.swaps, 1);
  EXPECT_THROW(ReadAdaptedConstants(path, 1), std::invalid_argument);
}

// The adapter hands each decision to the log as it makes it: while the run
// goes on, LOG.partial holds every decision so far; at the end, LOG holds them all.
TEST(AdaptLog, StreamsEachDecisionAsTheAdapterMakesIt) {
  pneuma_test::TempDir dir("adapt_log_adapter");
  const std::string path = dir.File("adapt.csv");
  auto slurp = [](const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  AdaptationChannel ch;
  Adapter ad(ch, {ParametricParams{}}, Settings());
  AdaptLogWriter log(path, false);
  ad.OnDecision([&](const AdaptCandidate& c) { log.Append(c); });
  Stream st{ch, ad};
  st.Run(Mismatched(), 10.5);
  ASSERT_EQ(ad.history().size(), 1u);
  EXPECT_EQ(slurp(PartialName(path)), AdaptLogCsv(ad.history()));
  st.Run(Mismatched(), 5.0);
  ASSERT_EQ(ad.history().size(), 2u);
  EXPECT_EQ(slurp(PartialName(path)), AdaptLogCsv(ad.history()));
  EXPECT_FALSE(std::filesystem::exists(path));
  log.Commit();
  EXPECT_EQ(slurp(path), AdaptLogCsv(ad.history()));
  EXPECT_FALSE(std::filesystem::exists(PartialName(path)));
}

// With adaptation on, the planner update (taking a freshly published set of
// constants included) and the reply path (pushing the sample) allocate nothing.
TEST(AdaptNoAlloc, PlannerSwapAndReplyAllocateNothing) {
  if (!test::kMallocCounterActive) GTEST_SKIP() << "malloc is owned by the sanitizer runtime";
  ASSERT_TRUE(test::MallocCounterWorks()) << "malloc interposition is not active";
  for (const char* name : {"chamber-sine", "hand-40"}) {
    const ProblemConfig cfg = ShippedProblemConfig(name);
    MpcController c(cfg, MakeSolver("boxddp"), MpcSettings{});
    ASSERT_EQ(c.AdaptRefusal(), "") << name;
    AdaptationChannel ch;
    c.AttachAdaptation(&ch);
    auto plant = MakeModelPlant(cfg);
    PlantSample s;
    double u[kMaxActuators];
    long plan_allocs = 0, reply_allocs = 0;
    const int ticks = std::string(name) == "hand-40" ? 6 : 20;
    for (int t = 0; t < ticks; ++t) {
      plant->Sample(s);
      const long reply = test::CountAllocations([&] { c.Reply(s, 1000 + t, u); });
      s.answered = true;
      for (int a = 0; a < c.n_act(); ++a) s.u_answered[a] = u[a];
      AdaptedConstants& slot = ch.constants().WriteSlot();  // as the adaptation thread: a new set every tick
      slot.n_act = c.n_act();
      slot.version = static_cast<uint64_t>(t + 1);
      for (int a = 0; a < c.n_act(); ++a) {
        slot.c[a] = ParametricParams{};
        slot.c[a].c7 *= 1.0 - 0.001 * t;
      }
      ch.constants().Publish();
      const long plan = test::CountAllocations([&] { c.PlanNow(s); });
      if (t >= 3) {
        plan_allocs += plan;
        reply_allocs += reply;
      }
      plant->Apply(u);
    }
    EXPECT_EQ(plan_allocs, 0) << name;
    EXPECT_EQ(reply_allocs, 0) << name;
    EXPECT_EQ(c.constants_swaps(), static_cast<uint64_t>(ticks)) << name;
    EXPECT_DOUBLE_EQ(c.PlanningConstants(0).c7, ParametricParams{}.c7 * (1.0 - 0.001 * (ticks - 1)));
    AdaptSample row;
    EXPECT_TRUE(ch.Pop(row));  // the reply path pushed its samples
  }
}

// Closed loop, lockstep: the MPC plans with the default constants against a
// model plant with the mismatched ones. With adaptation the tracking error
// of the last 10 s is lower than without.
double LastRmse(bool adapt, double seconds) {
  ProblemConfig cfg = ShippedProblemConfig("chamber-random");
  ProblemConfig plant_cfg = cfg;
  plant_cfg.parametric = Mismatched();
  MpcController c(cfg, MakeSolver("boxddp"), MpcSettings{});
  AdaptationChannel ch;
  AdaptSettings as = Settings();
  Adapter ad(ch, {c.PlanningConstants(0)}, as);
  if (adapt) c.AttachAdaptation(&ch);
  auto plant = MakeModelPlant(plant_cfg);
  PlantSample s;
  double u[kMaxActuators];
  double sse = 0;
  int n = 0;
  const int ticks = static_cast<int>(std::lround(seconds / cfg.dt));
  for (int t = 0; t < ticks; ++t) {
    plant->Sample(s);
    c.Reply(s, 1000 + t, u);
    if (s.t > seconds - 10.0) {
      const double e = (c.DesiredPressure(0, s.t) - s.p[0]) * 1e-3;
      sse += e * e;
      ++n;
    }
    s.answered = true;
    s.u_answered[0] = u[0];
    c.PlanNow(s);
    plant->Apply(u);
    if (adapt && t % 20 == 19) ad.Poll();
  }
  if (adapt) {
    EXPECT_GE(ad.counts().swaps, 1u);
    EXPECT_GE(c.constants_swaps(), 1u);
  }
  return std::sqrt(sse / n);
}

TEST(AdaptClosedLoop, ReducesTheTrackingErrorAgainstAMismatchedPlant) {
  const double without = LastRmse(false, 40.0), with = LastRmse(true, 40.0);
  EXPECT_LT(with, 0.9 * without) << "without " << without << " kPa, with " << with << " kPa";
  std::printf("closed loop, last 10 s of 40 s: RMSE without %.3f kPa, with adaptation %.3f kPa\n", without, with);
}

}  // namespace
}  // namespace pneuma

namespace pneuma {
namespace {

// The refit predicts as the planner does: each window holds its first row's
// inputs. With constant inputs that is the logged-inputs prediction; with a
// moving volume it is not.
TEST(AdaptRefit, HeldInputsPredictAsThePlannerDoes) {
  sysid::SysidLog still, moving;
  ParametricParams c;
  c.c5 = 0.05;
  double p = 3e5;
  for (int k = 0; k < 400; ++k) {
    const double u = (k / 10) % 2 ? 0.5 : -0.5;
    const double v = kV * (1.0 + 0.2 * std::sin(0.05 * k)), v_dot = kV * 0.2 * 0.05 / kDt * std::cos(0.05 * k);
    still.Append(k * kDt, u, p, kV, 0.0, kPc, kPr);
    moving.Append(k * kDt, u, p, v, v_dot, kPc, kPr);
    p = ParametricExactStep(c, p, u, ActuatorInputs{v, v_dot, kPc, kPr}, kPc, kPr, kDt);
  }
  EXPECT_DOUBLE_EQ(sysid::MultiStepRmsKpa(still, 0, still.size(), c, 0.2, 0, true),
                   sysid::MultiStepRmsKpa(still, 0, still.size(), c, 0.2, 0, false));
  EXPECT_NEAR(sysid::MultiStepRmsKpa(moving, 0, moving.size(), c, 0.2, 0, false), 0.0, 1e-3);  // the data's own inputs
  EXPECT_GT(sysid::MultiStepRmsKpa(moving, 0, moving.size(), c, 0.2, 0, true), 0.1);  // held: what the planner sees
}

}  // namespace
}  // namespace pneuma

namespace pneuma {
namespace {

// Four actuators, one refit period: the turns come one actuator at a time,
// every_s / n_act apart (hand-40: one muscle every 0.125 s), never all at once,
// and each actuator gets its own constants.
TEST(Adapter, SpreadsTheTurnsOverThePeriodRoundRobin) {
  constexpr int kAct = 4;
  AdaptationChannel ch;
  Adapter ad(ch, std::vector<ParametricParams>(kAct), Settings());
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> level(-1.0, 1.0);
  double p[kAct] = {3e5, 3e5, 3e5, 3e5}, u[kAct] = {}, p_des[kAct] = {};
  const ActuatorInputs in{kV, 0.0, kPc, kPr};
  for (int k = 0; k < static_cast<int>(14.0 / kDt); ++k) {
    PlantSample s;
    s.t = k * kDt;
    s.n_act = kAct;
    s.p_c = kPc;
    s.p_r = kPr;
    for (int a = 0; a < kAct; ++a) {
      if (k % 10 == 0) u[a] = level(rng);
      s.p[a] = p_des[a] = p[a];
      s.v[a] = kV;
    }
    ASSERT_TRUE(ch.Push(s, u, p_des));
    for (int a = 0; a < kAct; ++a)
      p[a] = ParametricExactStep(a == 2 ? Mismatched() : ParametricParams{}, p[a], u[a], in, kPc, kPr, kDt);
    ad.Poll();  // every row: the turn times are exact to a tick
  }
  ASSERT_EQ(ad.history().size(), static_cast<size_t>(kAct));
  for (int a = 0; a < kAct; ++a) {
    EXPECT_EQ(ad.history()[a].actuator, a);
    EXPECT_NEAR(ad.history()[a].t, 10.0 + a * 5.0 / kAct, 2 * kDt) << a;
  }
  // Only actuator 2's plant differs from the constants: only its candidate is better.
  EXPECT_EQ(ad.history()[2].outcome, AdaptOutcome::kAccepted) << ad.history()[2].reason;
  for (int a : {0, 1, 3}) EXPECT_EQ(ad.history()[a].outcome, AdaptOutcome::kRejected) << a;
  EXPECT_NE(ad.current(2).c7, ParametricParams{}.c7);
  EXPECT_EQ(ad.current(0).c7, ParametricParams{}.c7);
}

}  // namespace
}  // namespace pneuma

namespace pneuma {
namespace {

// A plant far from the constants (c7 at half): swap after swap moves c7 down
// by a trust radius, until the total-drift bound (max_drift radii of the
// problem's constants) holds it.
TEST(AdaptTrustRegion, TotalDriftIsBoundedOverManySwaps) {
  AdaptationChannel ch;
  AdaptSettings s = Settings();
  s.max_drift = 1.5;
  Adapter ad(ch, {ParametricParams{}}, s);
  Stream st{ch, ad};
  ParametricParams far;
  far.c7 *= 0.5;
  far.c9 *= 0.5;
  st.Run(far, 40.5);
  const ParametricParams c0;
  const double floor = c0.c7 - 1.5 * s.refit.trust.Radius(5, c0.c7);
  EXPECT_GE(Count(ad, AdaptOutcome::kAccepted), 2);
  for (const AdaptCandidate& c : ad.history()) EXPECT_GE(c.params.c7, floor * (1 - 1e-12)) << c.t;
  EXPECT_LT(ad.current(0).c7, c0.c7 - s.refit.trust.Radius(5, c0.c7));  // beyond one swap's step
}

}  // namespace
}  // namespace pneuma

namespace pneuma {
namespace {

// The three threads as `pneuma mpc --adapt` runs them (run under
// ThreadSanitizer in the CI's TSan stage): the reply path (this thread)
// pushes every answered sample, the planner thread plans from the offered
// ones and takes new constant sets between updates, the adapter thread
// drains the ring and refits. A run long enough for refits to happen.
TEST(AdaptThreads, PlannerTakesConstantsWhileTheAdapterRefits) {
  ProblemConfig cfg = ShippedProblemConfig("chamber-random");
  ProblemConfig plant_cfg = cfg;
  plant_cfg.parametric = Mismatched();
  MpcController c(cfg, MakeSolver("boxddp"), MpcSettings{});
  AdaptationChannel ch;
  Adapter ad(ch, {c.PlanningConstants(0)}, Settings());
  c.AttachAdaptation(&ch);
  auto plant = MakeModelPlant(plant_cfg);
  c.StartPlanner();
  ad.Start();
  PlantSample s;
  double u[kMaxActuators];
  const int ticks = static_cast<int>(std::lround(30.0 / cfg.dt));
  for (int t = 0; t < ticks; ++t) {
    plant->Sample(s);
    c.Reply(s, 1000 + t, u);
    s.answered = true;
    s.u_answered[0] = u[0];
    c.Offer(s);
    plant->Apply(u);
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  // The refits run at the lowest priority: give them time to finish.
  for (int i = 0; i < 600 && ad.counts().refits < 2; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ad.Stop();
  c.StopPlanner();
  const AdaptCounts n = ad.counts();
  EXPECT_GE(n.refits, 2u);
  EXPECT_GT(n.samples, 1000u);
  EXPECT_GT(c.planner_stats().plans, 100u);
  EXPECT_LE(c.constants_swaps(), n.swaps + n.reverts);  // the planner takes only what the adapter published
}

}  // namespace
}  // namespace pneuma
