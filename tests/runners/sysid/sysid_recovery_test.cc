// Recovery: logs from a simulated thin-plate chamber whose valve differs from
// the defaults (a_max +20 %, k -15 %, u0 +0.05 V; seeded 0.5 kPa sensor noise,
// a drifting supply), fitted through the same functions `pneuma sysid` uses.
//
// Bounds, measured on these seeds and why they are what they are:
// - Thin-plate: the structure is exact, so the Gompertz constants come back
//   within 0.6 % from the two-stage fit (areas per step, then shapes) and
//   within 0.05 % after the refinement (this seed and four others); the test
//   asks for the 5 %.
//   Its held-out 200 ms open-loop RMSE (0.53 kPa) is the sensor noise (0.5 kPa):
//   bound 0.7 kPa.
// - Parametric: a first-order model of the thin-plate plant has a structural
//   error (docs/physics.md, "Parametric pressure model" quotes ~15 kPa for 200 ms predictions on the
//   default plant). Measured on the held-out random data: 14.8 kPa fitted vs
//   16.5 kPa with the defaults here (one-step 3.4 kPa); over four more seed
//   sets 12.9-16.6 kPa fitted (defaults 14.8-17.0), one-step 3.5-4.3 kPa.
//   Bounds: 200 ms open-loop RMSE < 18 kPa (the structural figure plus the
//   seed spread), no worse than the default constants on the same rows, and
//   one-step < 5 kPa.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pneuma/models/parametric.h"
#include "pneuma/runners/sysid/fit_parametric.h"
#include "pneuma/runners/sysid/fit_thinplate.h"
#include "pneuma/runners/sysid/sysid_run.h"
#include "tests/runners/sysid/sysid_test_support.h"

namespace pneuma::sysid {
namespace {

using test_support::SimulateExperiment;
using test_support::TrueValve;

/// The three experiments once per test binary (the simulation is the slow part).
const std::vector<SysidLog>& Logs() {
  static const std::vector<SysidLog> logs = {SimulateExperiment(ExcitationKind::kSteps, 1, "steps.csv"),
                                             SimulateExperiment(ExcitationKind::kSweep, 2, "sweep.csv"),
                                             SimulateExperiment(ExcitationKind::kRandom, 3, "random.csv")};
  return logs;
}

double RelErr(double got, double want) { return std::abs(got - want) / std::abs(want); }

TEST(SysidRecovery, TheLogsAreClassifiedAsTheirPlans) {
  const auto fl = PrepareFitLogs(Logs(), {}, 0.3);
  EXPECT_EQ(fl[0].kind, ExcitationKind::kSteps);
  EXPECT_EQ(fl[1].kind, ExcitationKind::kSweep);
  EXPECT_EQ(fl[2].kind, ExcitationKind::kRandom);
  EXPECT_EQ(fl[2].train_end, 8400u);  // 12000 rows, 30 % held out
}

TEST(SysidRecovery, ThinPlateRecoversTheGompertzConstants) {
  const auto fl = PrepareFitLogs(Logs(), {}, 0.3);
  const ThinPlateFit fit = FitThinPlate(fl);
  const ValveParams truth = TrueValve();
  ASSERT_EQ(fit.stages.size(), 2u);
  for (const FitStage& st : fit.stages) EXPECT_TRUE(st.converged) << st.name << ": " << st.status;

  // Two-stage result (areas per step, then the shapes): within 5 %.
  const FitStage& b = fit.stages[0];
  ASSERT_EQ(b.names, (std::vector<std::string>{"ln a_max", "k", "u0"}));
  EXPECT_LT(RelErr(std::exp(b.values[0]), truth.a_max), 0.05) << std::exp(b.values[0]);
  EXPECT_LT(RelErr(b.values[1], truth.k), 0.05) << b.values[1];
  EXPECT_LT(RelErr(b.values[2], truth.u0), 0.05) << b.values[2];
  // After the refinement on the multi-step error: within 5 % too (in practice 0.05 %).
  EXPECT_LT(RelErr(fit.params.valve.a_max, truth.a_max), 0.05) << fit.params.valve.a_max;
  EXPECT_LT(RelErr(fit.params.valve.k, truth.k), 0.05) << fit.params.valve.k;
  EXPECT_LT(RelErr(fit.params.valve.u0, truth.u0), 0.05) << fit.params.valve.u0;
  EXPECT_EQ(fit.params.valve.b, 1.0);
  EXPECT_EQ(fit.params.valve.a_leak, truth.a_leak);

  // Every port area the steps determine lies on the true shapes (5 % where it is known to 2 %).
  int checked = 0;
  for (const AreaEstimate& a : fit.areas) {
    if (a.used_c && a.log_std_c < 0.02) {
      EXPECT_LT(RelErr(a.a_c, SupplyArea(truth, a.u)), 0.05) << "a_c at u = " << a.u;
      ++checked;
    }
    if (a.used_out && a.log_std_out < 0.02) {
      EXPECT_LT(RelErr(a.a_out, ExhaustArea(truth, a.u)), 0.05) << "a_out at u = " << a.u;
      ++checked;
    }
  }
  EXPECT_GE(checked, 20);
  EXPECT_FALSE(fit.dead_volume_fitted);  // volume-locked: not identifiable, held
  EXPECT_DOUBLE_EQ(fit.logged_volume, 5e-6);

  // Held-out prediction: the noise floor.
  PredictionErrors held;
  for (const FitLog& f : fl) held.Merge(EvaluatePredictions(ThinPlatePredictor(fit.params, fit.dead_volume), f.log,
                                                            f.train_end, f.size(), 0.2, 4));
  EXPECT_LT(held.open_loop_rmse_kpa, 0.7);
  EXPECT_LT(held.one_step_rmse_kpa, 0.8);
}

TEST(SysidRecovery, ThinPlateFindsTheDeadVolumeWhenThePistonMoves) {
  // The length sensor misses 1 cm^3 (say, a tube): logged v = true v - 1 cm^3.
  SysidLog steps = SimulateExperiment(ExcitationKind::kSteps, 1, "steps.csv");
  for (double& v : steps.v) v -= 1e-6;
  ExcitationSettings plan;
  plan.kind = ExcitationKind::kRandom;
  plan.seed = 3;
  PlantSimSettings ps = test_support::TruePlant(77);
  ps.moving = true;
  ps.volume = 2e-6;
  ps.l_amp = 12e-3;
  ps.freq_hz = 0.7;
  SysidLog moving = SimulatePlantLog(ps, MakeExcitation(plan, 200.0), "moving.csv");
  for (double& v : moving.v) v -= 1e-6;
  const ThinPlateFit fit = FitThinPlate(PrepareFitLogs({steps, moving}, {}, 0.3));
  ASSERT_TRUE(fit.dead_volume_fitted);
  EXPECT_NEAR(fit.dead_volume, 1e-6, 0.05e-6);
  EXPECT_LT(RelErr(fit.params.valve.a_max, TrueValve().a_max), 0.05);
  EXPECT_LT(RelErr(fit.params.valve.k, TrueValve().k), 0.05);
  EXPECT_LT(RelErr(fit.params.valve.u0, TrueValve().u0), 0.05);
}

TEST(SysidRecovery, ParametricPredictsHeldOutDataWithinTheBound) {
  const auto fl = PrepareFitLogs(Logs(), {}, 0.3);
  const ParametricFit fit = FitParametric(fl);
  ASSERT_EQ(fit.stages.size(), 3u);
  for (const FitStage& st : fit.stages) EXPECT_TRUE(st.converged) << st.name << ": " << st.status;
  EXPECT_EQ(fit.params.Explain(), "");
  EXPECT_FALSE(fit.fitted_c5);
  EXPECT_FALSE(fit.fitted_c6);
  EXPECT_EQ(fit.horizon_steps, 40);
  // Each stage improves on its start; the refinement on the stage-2 optimum.
  EXPECT_LT(fit.stages[1].rms_kpa, fit.stages[1].initial_rms);
  EXPECT_LE(fit.stages[2].rms_kpa, fit.stages[1].rms_kpa + 1e-9);
  // Uncertainty: finite and small relative to the values for the well-determined constants.
  const FitStage& u = fit.final_uncertainty;
  ASSERT_EQ(u.values.size(), 7);
  for (Eigen::Index i = 0; i < u.values.size(); ++i) {
    EXPECT_TRUE(std::isfinite(u.std_error[i]));
    EXPECT_LT(u.std_error[i], 0.1 * std::abs(u.values[i]) + 1e-3) << u.names[static_cast<std::size_t>(i)];
  }

  const FitLog& random = fl[2];
  const PredictionErrors fitted =
      EvaluatePredictions(ParametricPredictor(fit.params), random.log, random.train_end, random.size(), 0.2);
  const PredictionErrors defaults =
      EvaluatePredictions(ParametricPredictor(ParametricParams{}), random.log, random.train_end, random.size(), 0.2);
  EXPECT_EQ(fitted.horizon_steps, 40);
  EXPECT_LT(fitted.open_loop_rmse_kpa, 18.0);
  EXPECT_LE(fitted.open_loop_rmse_kpa, defaults.open_loop_rmse_kpa);
  EXPECT_LT(fitted.one_step_rmse_kpa, 5.0);
  RecordProperty("heldout_open_loop_rmse_kpa", std::to_string(fitted.open_loop_rmse_kpa));
  RecordProperty("heldout_open_loop_rmse_kpa_defaults", std::to_string(defaults.open_loop_rmse_kpa));
}

TEST(SysidRecovery, ParametricFitsTheVolumeTermsWhenThePistonMoves) {
  ExcitationSettings plan;
  plan.kind = ExcitationKind::kRandom;
  plan.seed = 3;
  PlantSimSettings ps = test_support::TruePlant(77);
  ps.moving = true;
  ps.volume = 2e-6;
  ps.l_amp = 12e-3;
  ps.freq_hz = 0.7;
  const SysidLog moving = SimulatePlantLog(ps, MakeExcitation(plan, 200.0), "moving.csv");
  const auto fl = PrepareFitLogs({Logs()[1], moving}, {}, 0.3);
  const ParametricFit fit = FitParametric(fl);
  EXPECT_TRUE(fit.fitted_c5);
  EXPECT_TRUE(fit.fitted_c6);
  EXPECT_LT(fit.params.c5, 0.0);  // compression raises the pressure: -kappa v_dot / v p
  const FitLog& f = fl[1];
  const double fitted =
      EvaluatePredictions(ParametricPredictor(fit.params), f.log, f.train_end, f.size(), 0.2).open_loop_rmse_kpa;
  const double defaults =
      EvaluatePredictions(ParametricPredictor(ParametricParams{}), f.log, f.train_end, f.size(), 0.2).open_loop_rmse_kpa;
  EXPECT_LT(fitted, 18.0);
  EXPECT_LT(fitted, 0.6 * defaults);  // the defaults know nothing of the moving volume
}

TEST(SysidRecovery, ParameterTemplatedStepMatchesTheModelsExactStep) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int i = 0; i < 500; ++i) {
    ParametricParams c;
    c.c2 = -0.1 + 0.2 * U(rng);
    c.c3 = 5 + 20 * U(rng);
    c.c4 = 2000 * U(rng);
    c.c5 = -0.5 * U(rng);
    c.c6 = 0.3 * U(rng);
    c.c7 = 10 + 90 * U(rng);
    c.c8 = -0.5 + U(rng);
    c.c9 = 1 + 5 * U(rng);
    c.cg = 0.02 + 0.1 * U(rng);
    ActuatorInputs in;
    in.v = (2 + 4 * U(rng)) * 1e-6;
    in.v_dot = (U(rng) - 0.5) * 2e-6;
    in.p_c = 6.2e5 + 1e4 * U(rng);
    in.p_r = 1.0e5 + 2e3 * U(rng);
    const double p = in.p_r + (in.p_c - in.p_r) * U(rng), u = -1 + 2 * U(rng);
    const double dt = i % 7 == 0 ? 1e-9 : 0.005;  // also the series branch
    const double want = ParametricExactStep(c, p, u, in, in.p_c, in.p_r, dt);
    SysidLog row;  // one step: row 0 -> row 1
    row.Append(0.0, u, p, in.v, in.v_dot, in.p_c, in.p_r);
    row.Append(dt, u, p, in.v, in.v_dot, in.p_c, in.p_r);
    const double got = ParametricFitStep(c, p, row, 0);
    EXPECT_NEAR(got, want, 1e-9 * std::abs(want)) << i;
  }
}

TEST(SysidRecovery, ThinPlatePredictorMatchesTheFineSimulation) {
  // Noise-free log from the truth: the fit's integrator (1 ms RK4 substeps) tracks it.
  PlantSimSettings ps = test_support::TruePlant(5);
  ps.noise_pa = 0;
  ExcitationSettings plan;
  plan.kind = ExcitationKind::kRandom;
  plan.random.duration_s = 10;
  const SysidLog log = SimulatePlantLog(ps, MakeExcitation(plan, 200.0), "clean");
  ThinPlateParams truth;
  truth.valve = TrueValve();
  const PredictionErrors e = EvaluatePredictions(ThinPlatePredictor(truth, 0.0), log, 0, log.size(), 0.2, 5);
  EXPECT_LT(e.open_loop_rmse_kpa, 0.05);
}

TEST(SysidRecovery, DelayCommandShiftsTheCommandColumn) {
  SysidLog log;
  for (int k = 0; k < 30; ++k) log.Append(k * 0.005, k, 2e5 + k, 5e-6, 0, 6.2e5, 1e5);
  const SysidLog d = DelayCommand(log, 2);
  ASSERT_EQ(d.size(), 28u);
  EXPECT_EQ(d.t[0], log.t[2]);
  EXPECT_EQ(d.p[0], log.p[2]);
  EXPECT_EQ(d.u[0], log.u[0]);
  EXPECT_EQ(d.u[27], log.u[27]);  // the sample of row 29 with the command of row 27
  EXPECT_EQ(DelayCommand(log, 0).u, log.u);
}

TEST(SysidRecovery, AutoInputDelayFindsAPlantThatAnswersOneSampleLate) {
  // The plant acts on the previous sample's command; the log records the command sent.
  test_support::TempDir dir("sysid_delay");
  std::vector<std::string> files;
  for (auto [kind, seed, name] : {std::tuple{ExcitationKind::kSteps, 1, "steps.csv"},
                                  std::tuple{ExcitationKind::kRandom, 3, "random.csv"}}) {
    ExcitationSettings plan;
    plan.kind = kind;
    plan.seed = static_cast<std::uint64_t>(seed);
    const std::vector<double> sent = MakeExcitation(plan, 200.0);
    std::vector<double> applied(sent.size());
    applied[0] = -5.0;
    for (std::size_t k = 1; k < sent.size(); ++k) applied[k] = sent[k - 1];
    SysidLog log = SimulatePlantLog(test_support::TruePlant(1000 + static_cast<std::uint64_t>(seed)), applied, name);
    log.u = sent;
    files.push_back(dir.File(name));
    WriteLogCsv(files.back(), log);
  }
  SysidOptions o;
  o.logs = files;
  o.model = SysidModel::kThinPlate;
  o.auto_input_delay = true;
  o.validation_stride = 10;
  const SysidOutcome out = RunSysid(o);
  EXPECT_EQ(out.input_delay_ticks, 1);
  ASSERT_EQ(out.delay_scores.size(), 4u);
  EXPECT_LT(out.delay_scores[1].second, 0.5 * out.delay_scores[0].second);
  const ValveParams truth = TrueValve();
  EXPECT_LT(RelErr(out.thinplate->params.valve.a_max, truth.a_max), 0.05);
  EXPECT_LT(RelErr(out.thinplate->params.valve.k, truth.k), 0.05);
  EXPECT_LT(RelErr(out.thinplate->params.valve.u0, truth.u0), 0.05);
  EXPECT_LT(out.headline.open_loop_rmse_kpa, 0.7);
  EXPECT_NE(out.params_text.find("delayed by 1 sample(s)"), std::string::npos);
}

TEST(SysidRecovery, FitsExplainMissingExperiments) {
  const auto only_steps = PrepareFitLogs({Logs()[0]}, {}, 0.3);
  try {
    FitParametric(only_steps);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("needs a sweep log"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("steps.csv (steps)"), std::string::npos) << e.what();
  }
  const auto no_steps = PrepareFitLogs({Logs()[2]}, {}, 0.3);
  try {
    FitThinPlate(no_steps);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("needs at least one steps log"), std::string::npos) << e.what();
  }
  // A kind named by the user wins over the classification.
  const auto named = PrepareFitLogs({Logs()[2]}, {ExcitationKind::kSweep}, 0.3);
  EXPECT_EQ(named[0].kind, ExcitationKind::kSweep);
  EXPECT_TRUE(named[0].kind_given);
  EXPECT_THROW(PrepareFitLogs({Logs()[2]}, {}, 0.95), std::invalid_argument);
}

}  // namespace
}  // namespace pneuma::sysid
