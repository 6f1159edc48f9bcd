// The simulated rig, the planner's chamber model and the identification's
// residuals evaluate the same physics functions (models/chamber.h,
// models/parametric.h, models/rk4.h): at seeded random states they agree to
// the last bit. A copy of an equation in any of them would differ in rounding
// at some state.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "pneuma/hardware/sim/sim_rig.h"
#include "pneuma/models/autodiff.h"
#include "pneuma/models/chamber.h"
#include "pneuma/models/parametric.h"
#include "pneuma/runners/sysid/fit_parametric.h"
#include "pneuma/runners/sysid/fit_thinplate.h"

namespace pneuma::sysid {
namespace {

constexpr int kStates = 2000;

RigConfig TwoMuscleRig() {
  RigConfig c;
  c.n_act = 2;
  c.mode = RigMode::kHand;
  c.compressor = CompressorModel::kReservoir;
  c.valve.a_max = 9.6e-7;
  c.valve.k = 2.125;
  c.valve.u0 = 0.45;
  return c;
}

TEST(SysidSharedPhysics, SimulatorPlannerAndFitResidualRatesAreBitIdentical) {
  const RigConfig cfg = TwoMuscleRig();
  SimRig rig(cfg);
  ASSERT_EQ(rig.state_size(), 4 * 2 + 2 + 1);
  const int ic = 4 * 2 + 2;  // reservoir pressure state
  ThinPlateParams params;
  params.gas = cfg.gas;
  params.valve = cfg.valve;
  params.delta = cfg.delta;
  params.a_seal = cfg.muscle_a_seal;
  const ThinPlateChamber planner(params);
  const ThinPlateOde fit(cfg.gas, cfg.delta);
  const double v_base = cfg.joint.v_dead + cfg.TubeVolumeM3();

  std::mt19937_64 rng(20261220);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<double> x(static_cast<std::size_t>(rig.state_size())), f(x.size());
  int compared = 0;
  for (int n = 0; n < kStates; ++n) {
    x.assign(x.size(), 0.0);
    const double p_c = 4e5 + 4e5 * U(rng), th_dot = 4.0 * (U(rng) - 0.5);
    x[static_cast<std::size_t>(ic)] = p_c;
    x[8] = 0.0;  // th = 0: the volume is v_base + area * l_mid on both sides
    x[9] = th_dot;
    for (int i = 0; i < 2; ++i) {
      x[static_cast<std::size_t>(4 * i)] = cfg.p_room * (0.5 + U(rng)) + (p_c - cfg.p_room) * U(rng);
      x[static_cast<std::size_t>(4 * i + 1)] = -2.0 + 4.0 * U(rng);  // spool position: the valve's command
    }
    ASSERT_TRUE(rig.Rhs(x.data(), f.data()));
    for (int i = 0; i < 2; ++i) {
      const double sign = i == 0 ? 1.0 : -1.0;
      ActuatorInputs in;
      in.v = v_base + cfg.joint.area * cfg.joint.l_mid;
      in.v_dot = sign * cfg.joint.area * cfg.joint.r_p * th_dot;
      in.p_c = p_c;
      in.p_r = cfg.p_room;
      const double p = x[static_cast<std::size_t>(4 * i)], u = x[static_cast<std::size_t>(4 * i + 1)];
      const double sim = f[static_cast<std::size_t>(4 * i)];
      const double plan = planner.PressureRate(p, u, in);
      const double a_c = SupplyArea(params.valve, u), a_out = ExhaustArea(params.valve, u) + params.a_seal;
      const double ident = fit.Rate(p, a_c, a_out, in.v, in.v_dot, in.p_c, in.p_r);
      // The fit differentiates its residuals with the constants as Dual: the same values.
      const ValveParamsT<Dual<3>> dv{SeedDual<3>(params.valve.a_max, 0), Dual<3>(params.valve.a_leak), Dual<3>(1.0),
                                     SeedDual<3>(params.valve.k, 1), SeedDual<3>(params.valve.u0, 2)};
      const Dual<3> ident_ad = fit.Rate(Dual<3>(p), Dual<3>(SupplyArea(dv, u)), Dual<3>(ExhaustArea(dv, u) + params.a_seal),
                                        Dual<3>(in.v), in.v_dot, in.p_c, in.p_r);
      ASSERT_EQ(sim, plan) << "state " << n << " actuator " << i;
      ASSERT_EQ(sim, ident) << "state " << n << " actuator " << i;
      ASSERT_EQ(sim, ident_ad.value()) << "state " << n << " actuator " << i;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 2 * kStates);
}

/// A log of random rows: each row k -> k + 1 is one step of the fits' maps.
SysidLog RandomRows(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  SysidLog L;
  L.source = "random rows";
  for (int k = 0; k < 400; ++k)
    L.Append(0.005 * k, -1.5 + 3.0 * U(rng), 1.2e5 + 4.5e5 * U(rng), (2 + 6 * U(rng)) * 1e-6, (U(rng) - 0.5) * 2e-6,
             6.0e5 + 4e4 * U(rng), 1.0e5 + 3e3 * U(rng));
  return L;
}

TEST(SysidSharedPhysics, ThinPlatePredictorIsTheFitResidualStep) {
  const SysidLog L = RandomRows(7);
  ThinPlateParams params;
  params.valve.a_max = 9.6e-7;
  params.a_seal = 1e-8;
  const StepPredictor predict = ThinPlatePredictor(params, 0.0, 1e-3);
  const ThinPlateOde ode(params.gas, params.delta);
  const double a_open = params.valve.a_max + params.valve.a_leak + params.a_seal;
  for (std::size_t k = 0; k + 1 < L.size(); ++k) {
    // The predictor's substeps: at most 1 ms, and inside RK4's stability bound (with margin 2).
    const double h = std::min(1e-3, 2.0 / ChamberStiffestRate(ode.gas, a_open, L.v[k]));
    const int n = static_cast<int>(std::ceil((L.t[k + 1] - L.t[k]) / h - 1e-9));
    const double a_c = SupplyArea(params.valve, L.u[k]), a_out = ExhaustArea(params.valve, L.u[k]) + params.a_seal;
    ASSERT_EQ(ode.Step(L, k, L.p[k], a_c, a_out, 0.0, n), predict(L, k, L.p[k])) << k << " (" << n << " substeps)";
  }
}

TEST(SysidSharedPhysics, ParametricFitStepIsTheModelsExactStep) {
  const SysidLog L = RandomRows(8);
  ParametricParams c;
  c.c5 = -0.2;
  c.c6 = 0.1;
  const StepPredictor predict = ParametricPredictor(c);
  const ParametricParamsT<Dual<9>> cd = c.Cast<Dual<9>>();
  for (std::size_t k = 0; k + 1 < L.size(); ++k) {
    const ActuatorInputs in{L.v[k], L.v_dot[k], L.p_c[k], L.p_r[k]};
    const double model = ParametricExactStep(c, L.p[k], L.u[k], in, L.p_c[k], L.p_r[k], L.t[k + 1] - L.t[k]);
    ASSERT_EQ(predict(L, k, L.p[k]), model) << k;
    ASSERT_EQ(ParametricFitStep(cd, Dual<9>(L.p[k]), L, k).value(), model) << k;
  }
}

}  // namespace
}  // namespace pneuma::sysid
