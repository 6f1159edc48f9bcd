// The simulated rig's plant: determinism, physics sanity against the spec's
// figures, the exact sparse Jacobian, and CVODES/KLU against a fine RK4.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "pneuma/hardware/sim/sim_rig.h"
#include "pneuma/models/chamber.h"

namespace pneuma {
namespace {

RigConfig QuietChamber(double rate_hz = 1000.0) {
  RigConfig c;
  c.mode = RigMode::kChamber;
  c.n_act = 1;
  c.rate_hz = rate_hz;
  c.compressor = CompressorModel::kIdeal;
  c.WithoutNoise();
  return c;
}

void Hold(SimRig& rig, double u, double seconds) {
  std::vector<double> cmd(rig.n_act(), u);
  const auto ticks = static_cast<int>(std::lround(seconds / rig.dt()));
  for (int k = 0; k < ticks; ++k) rig.Advance(cmd.data());
}

// Time [s] from the command step to 90 % of the way to the final value,
// interpolated linearly between ticks (truth pressure of actuator 0).
double RiseTime90(SimRig& rig, double u_from, double u_to, double settle_s = 0.5, double observe_s = 0.5) {
  Hold(rig, u_from, settle_s);
  const double p0 = rig.true_pressure(0);
  std::vector<double> t{0.0}, p{p0};
  std::vector<double> cmd(rig.n_act(), u_to);
  const auto ticks = static_cast<int>(std::lround(observe_s / rig.dt()));
  for (int k = 1; k <= ticks; ++k) {
    rig.Advance(cmd.data());
    t.push_back(k * rig.dt());
    p.push_back(rig.true_pressure(0));
  }
  const double target = p0 + 0.9 * (p.back() - p0);
  for (std::size_t k = 1; k < p.size(); ++k) {
    const bool crossed = p0 < p.back() ? p[k] >= target : p[k] <= target;
    if (crossed) return t[k - 1] + (target - p[k - 1]) / (p[k] - p[k - 1]) * (t[k] - t[k - 1]);
  }
  return -1.0;
}

// The spec's reference: a static valve on a 5 cm^3 chamber (no spool lag, no tube).
double StaticValveRiseTime(double u, double p0) {
  ThinPlateParams params;
  const ThinPlateChamber chamber(params);
  ActuatorInputs in;
  in.v = 5e-6;
  const double h = 1e-6;
  double p = p0;
  // Final value: integrate long.
  double pf = p0;
  for (int k = 0; k < 500000; ++k) {
    auto f = [&](double q) { return chamber.PressureRate(q, u, in); };
    const double k1 = f(pf), k2 = f(pf + 0.5 * h * k1), k3 = f(pf + 0.5 * h * k2), k4 = f(pf + h * k3);
    pf += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  const double target = p0 + 0.9 * (pf - p0);
  for (int k = 0; k < 500000; ++k) {
    auto f = [&](double q) { return chamber.PressureRate(q, u, in); };
    const double k1 = f(p), k2 = f(p + 0.5 * h * k1), k3 = f(p + 0.5 * h * k2), k4 = f(p + h * k3);
    const double next = p + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    if ((pf > p0 && next >= target) || (pf < p0 && next <= target))
      return (k + (target - p) / (next - p)) * h;
    p = next;
  }
  return -1;
}

TEST(SimRigPhysics, FillAndVentRiseTimesMatchTheSpecLoosely) {
  SimRig fill_rig(QuietChamber());
  const double fill = RiseTime90(fill_rig, -5.0, 5.0);
  SimRig vent_rig(QuietChamber());
  const double vent = RiseTime90(vent_rig, 5.0, -5.0);
  RigConfig long_tube = QuietChamber();
  long_tube.tube_length = kLongTubeLength;
  SimRig fill_long(long_tube);
  const double fill_l = RiseTime90(fill_long, -5.0, 5.0);
  SimRig vent_long(long_tube);
  const double vent_l = RiseTime90(vent_long, 5.0, -5.0);
  const double ref_fill = StaticValveRiseTime(5.0, 101.325e3);
  const double ref_vent = StaticValveRiseTime(-5.0, 620e3);
  std::printf("[ figures  ] 90%% rise, static valve 5 cm^3 (spec ~26 / ~44 ms): fill %.1f ms, vent %.1f ms\n",
              ref_fill * 1e3, ref_vent * 1e3);
  std::printf("[ figures  ] 90%% rise, rig chamber, short tube: fill %.1f ms, vent %.1f ms\n", fill * 1e3, vent * 1e3);
  std::printf("[ figures  ] 90%% rise, rig chamber, long tube (2 m, %.1f cm^3): fill %.1f ms, vent %.1f ms\n",
              (long_tube.chamber_volume + long_tube.TubeVolumeM3()) * 1e6, fill_l * 1e3, vent_l * 1e3);
  EXPECT_NEAR(ref_fill, 0.026, 0.004);
  EXPECT_NEAR(ref_vent, 0.044, 0.006);
  // A bit slower than the static valve: spool lag and the tube delay.
  EXPECT_GT(fill, ref_fill);
  EXPECT_LT(fill, 0.040);
  EXPECT_GT(vent, ref_vent);
  EXPECT_LT(vent, 0.060);
  // The long tube's volume and delay slow both down a lot.
  EXPECT_GT(fill_l, 1.5 * fill);
  EXPECT_GT(vent_l, 1.5 * vent);
}

TEST(SimRigPhysics, SteadyStateNearFiveHundredKpaAtZeroWithoutNoise) {
  SimRig rig(QuietChamber(200.0));
  Hold(rig, -1.0, 0.2);
  Hold(rig, 0.0, 4.0);
  const double p_up = rig.true_pressure(0);
  SimRig rig2(QuietChamber(200.0));
  Hold(rig2, 5.0, 0.3);
  Hold(rig2, 0.0, 4.0);
  const double p_down = rig2.true_pressure(0);
  std::printf("[ figures  ] steady state at u = 0 (chamber, no noise): %.1f kPa from below, %.1f kPa from above\n",
              p_up / 1e3, p_down / 1e3);
  EXPECT_NEAR(p_up, 500e3, 15e3);
  EXPECT_NEAR(p_down, p_up, 1e3);
  // The sensor reading is the low-passed truth.
  EXPECT_NEAR(rig.sensors().p[0], p_up, 50.0);
}

TEST(SimRigPhysics, SpoolNoiseMakesTheSteadyStateNearZeroSeedDependent) {
  std::vector<double> finals;
  for (std::uint64_t seed : {1u, 1u, 2u}) {
    RigConfig c = QuietChamber(200.0);
    c.spool_noise_std = 0.02;
    c.seed = seed;
    SimRig rig(c);
    Hold(rig, 0.0, 2.0);
    finals.push_back(rig.true_pressure(0));
  }
  EXPECT_EQ(finals[0], finals[1]);              // same seed: bitwise the same
  EXPECT_GT(std::fabs(finals[0] - finals[2]), 10.0);  // another seed: another state [Pa]
}

TEST(SimRigPhysics, DeterministicForASeed) {
  RigConfig c;  // the defaults: 40 muscles, every noise source on
  c.disturbance_std = 0.01;
  c.stale_probability = 0.05;
  auto run = [&](std::uint64_t seed) {
    c.seed = seed;
    SimRig rig(c);
    std::vector<double> u(c.n_act), out;
    for (int k = 0; k < 40; ++k) {
      for (int i = 0; i < c.n_act; ++i) u[i] = 0.3 * std::sin(0.2 * k + i);
      const RigSensors& s = rig.Advance(u.data());
      out.push_back(s.p_c);
      for (int i = 0; i < c.n_act; ++i) {
        out.push_back(s.p[i]);
        out.push_back(s.v[i]);
        out.push_back(s.v_dot[i]);
      }
      out.push_back(rig.joint_angle(3));
    }
    return out;
  };
  const auto a = run(7), b = run(7), other = run(8);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) ASSERT_EQ(a[k], b[k]) << "entry " << k;
  EXPECT_NE(a, other);
}

TEST(SimRigPhysics, JointMovesTowardTheHigherPressure) {
  for (int side : {0, 1}) {
    RigConfig c;
    c.n_act = 2;
    c.WithoutNoise();
    SimRig rig(c);
    double u[2] = {-1.0, -1.0};
    u[side] = 1.0;
    for (int k = 0; k < 100; ++k) rig.Advance(u);
    const double th = rig.joint_angle(0);
    std::printf("[ figures  ] joint, muscle %d filled: p = %.0f / %.0f kPa, th = %.3f rad\n", side,
                rig.true_pressure(0) / 1e3, rig.true_pressure(1) / 1e3, th);
    EXPECT_GT(rig.true_pressure(side), rig.true_pressure(1 - side) + 100e3);
    if (side == 0) EXPECT_GT(th, 0.1);
    else EXPECT_LT(th, -0.1);
    // The end stop holds it near th_max.
    EXPECT_LT(std::fabs(th), c.joint.th_max + 0.05);
    // The measured volume follows the angle: the filled muscle is longer.
    EXPECT_GT(rig.sensors().v[side], rig.sensors().v[1 - side]);
  }
}

TEST(SimRigPhysics, CompressorSagsUnderHeavyUseAndRecoversWithHysteresis) {
  RigConfig c;  // 40 muscles, reservoir compressor
  c.WithoutNoise();
  SimRig rig(c);
  std::vector<double> u(c.n_act);
  double p_min = 1e9;
  bool was_on = rig.pump_on();
  int switched_on = 0, switched_off = 0;
  double prev_ps = rig.supply_pressure();
  auto step = [&]() {
    rig.Advance(u.data());
    const double ps = rig.supply_pressure();
    p_min = std::min(p_min, ps);
    if (rig.pump_on() != was_on) {
      // The pump switches only across the thresholds (decided on the tick's end pressure).
      if (rig.pump_on()) {
        ++switched_on;
        EXPECT_LT(ps, c.p_on);
      } else {
        ++switched_off;
        EXPECT_GT(ps, c.p_off);
      }
      was_on = rig.pump_on();
    }
    prev_ps = ps;
  };
  // Heavy use: every muscle cycled full fill / full vent every 50 ms for 1 s.
  for (int k = 0; k < 200; ++k) {
    std::fill(u.begin(), u.end(), (k / 10) % 2 == 0 ? 5.0 : -5.0);
    step();
  }
  const double sagged = rig.supply_pressure();
  std::printf("[ figures  ] compressor: min %.1f kPa under heavy use (40 muscles cycling)\n", p_min / 1e3);
  EXPECT_LT(p_min, c.p_on);  // sagged below the pump's switch-on pressure
  EXPECT_GE(switched_on, 1);
  // Quiet valves (vent): the pump brings it back above p_off and switches off.
  std::fill(u.begin(), u.end(), -1.0);
  for (int k = 0; k < 400; ++k) step();
  std::printf("[ figures  ] compressor: %.1f kPa after heavy use, %.1f kPa 2 s later (pump %s)\n", sagged / 1e3,
              rig.supply_pressure() / 1e3, rig.pump_on() ? "on" : "off");
  EXPECT_GE(switched_off, 1);
  EXPECT_FALSE(rig.pump_on());
  EXPECT_GT(rig.supply_pressure(), c.p_on);
  EXPECT_LT(rig.supply_pressure(), c.p_off + 20e3);
  (void)prev_ps;
}

TEST(SimRigPhysics, TubeDelayHoldsTheSpoolUntilTheCommandArrives) {
  RigConfig c = QuietChamber(200.0);
  c.tube_length = kLongTubeLength;  // 5.83 ms > one 5 ms tick
  SimRig rig(c);
  Hold(rig, -1.0, 0.1);
  const double s0 = rig.spool_position(0);
  double u = 2.0;
  rig.Advance(&u);
  EXPECT_NEAR(rig.spool_position(0), s0, 1e-9);  // the command is still in the tube
  rig.Advance(&u);
  EXPECT_GT(rig.spool_position(0), s0 + 0.5);    // arrived 0.83 ms into this tick
  EXPECT_EQ(rig.applied_command(0), 2.0);
  u = 9.0;  // clamped to the hardware range
  rig.Advance(&u);
  EXPECT_EQ(rig.applied_command(0), 5.0);
}

TEST(SimRigPhysics, RateMatchesTheChamberModel) {
  RigConfig c = QuietChamber(200.0);
  SimRig rig(c);
  Hold(rig, 0.1, 0.05);
  std::vector<double> f(rig.state_size());
  ASSERT_TRUE(rig.Rhs(rig.state(), f.data()));
  ThinPlateParams params;
  params.a_seal = 0.0;
  const ThinPlateChamber chamber(params);
  ActuatorInputs in;
  in.v = c.chamber_volume + c.TubeVolumeM3();
  const double expect = chamber.PressureRate(rig.state()[0], rig.state()[1], in);
  EXPECT_NEAR(f[0], expect, 1e-9 * std::fabs(expect) + 1e-6);
  EXPECT_NEAR(in.v, 5e-6, 1e-12);  // 5 cm^3 with the short tube
}

TEST(SimRigPhysics, SparseJacobianIsExact) {
  RigConfig c;
  c.n_act = 4;
  c.WithoutNoise();
  c.stop_stiffness = 50.0;
  SimRig rig(c);
  std::vector<double> u(4);
  for (int k = 0; k < 30; ++k) {
    for (int i = 0; i < 4; ++i) u[i] = 0.4 * std::sin(0.3 * k + 1.7 * i);
    rig.Advance(u.data());
  }
  const int nx = rig.state_size();
  EXPECT_EQ(nx, 4 * 4 + 2 * 2 + 1);
  std::vector<double> x(rig.state(), rig.state() + nx), jac(nx * nx), fp(nx), fm(nx);
  rig.JacobianDense(x.data(), jac.data());
  int nonzero = 0;
  for (double v : jac) nonzero += v != 0.0;
  EXPECT_LE(nonzero, rig.jacobian_nonzeros());
  for (int col = 0; col < nx; ++col) {
    std::vector<double> xp = x, xm = x;
    const double h = 1e-6 * std::max(std::fabs(x[col]), 1e-3);
    xp[col] += h;
    xm[col] -= h;
    ASSERT_TRUE(rig.Rhs(xp.data(), fp.data()));
    ASSERT_TRUE(rig.Rhs(xm.data(), fm.data()));
    for (int row = 0; row < nx; ++row) {
      const double fd = (fp[row] - fm[row]) / (2 * h);
      const double exact = jac[row * nx + col];
      EXPECT_NEAR(exact, fd, 1e-5 * std::max(1.0, std::fabs(fd)) + 1e-4 * std::fabs(fd))
          << "row " << row << " col " << col;
    }
  }
}

TEST(SimRigPhysics, CvodesKluAgreesWithFineRk4) {
  for (double rtol : {1e-5, 1e-9}) {  // the default, and tight
    RigConfig c;
    c.n_act = 4;
    c.WithoutNoise();
    c.rtol = rtol;
    RigConfig r = c;
    r.integrator = RigIntegrator::kRk4;
    r.rk4_substeps = 2000;  // 2.5 us steps
    SimRig cv(c), rk(r);
    std::vector<double> u(4);
    double max_dp = 0, max_dth = 0, max_dps = 0, max_p = 0;
    long steps = 0;
    for (int k = 0; k < 60; ++k) {  // 0.3 s: fills, vents, joint motion, a command every tick
      for (int i = 0; i < 4; ++i) u[i] = (k < 20 ? 3.0 : 0.5) * std::sin(0.25 * k + 1.3 * i);
      cv.Advance(u.data());
      rk.Advance(u.data());
      steps += cv.last_internal_steps();
      for (int i = 0; i < 4; ++i) {
        max_dp = std::max(max_dp, std::fabs(cv.true_pressure(i) - rk.true_pressure(i)));
        max_p = std::max(max_p, cv.true_pressure(i));
      }
      for (int j = 0; j < 2; ++j) max_dth = std::max(max_dth, std::fabs(cv.joint_angle(j) - rk.joint_angle(j)));
      max_dps = std::max(max_dps, std::fabs(cv.supply_pressure() - rk.supply_pressure()));
    }
    std::printf(
        "[ figures  ] CVODES (rtol %.0e) vs RK4 2.5 us, 0.3 s, 4 muscles: max |dp| %.3g Pa, |dth| %.3g rad, |dp_c| "
        "%.3g Pa; %.1f CVODES steps/tick\n",
        rtol, max_dp, max_dth, max_dps, steps / 60.0);
    EXPECT_TRUE(cv.healthy());
    EXPECT_TRUE(rk.healthy());
    EXPECT_GT(max_p, 300e3);  // the horizon did exercise the valves
    EXPECT_LT(max_dp, rtol > 1e-7 ? 100.0 : 1.0);  // [Pa]; the sensor noise is 500 Pa
    EXPECT_LT(max_dth, rtol > 1e-7 ? 2e-4 : 1e-6);
    EXPECT_LT(max_dps, rtol > 1e-7 ? 10.0 : 0.1);
  }
}

TEST(SimRigPhysics, SensorsReportQuantizedLengthAndNoisyFilteredPressure) {
  RigConfig c;
  c.n_act = 2;
  SimRig rig(c);
  double u[2] = {0.6, -1.0};
  double sum = 0, sum2 = 0;
  int count = 0;
  for (int k = 0; k < 400; ++k) {
    const RigSensors& s = rig.Advance(u);
    EXPECT_EQ(s.t_ns, (k + 1) * 5000000LL);
    EXPECT_TRUE(s.valid[0] && s.valid[1]);
    // v = v_dead + tube + A * l with l on the 0.05 mm grid.
    const double l = (s.v[0] - c.joint.v_dead - c.TubeVolumeM3()) / c.joint.area;
    EXPECT_NEAR(l / c.length_resolution, std::round(l / c.length_resolution), 1e-6);
    if (k >= 200) {
      const double e = s.p[1] - rig.filtered_pressure(1);
      sum += e;
      sum2 += e * e;
      ++count;
    }
  }
  const double std_dev = std::sqrt(sum2 / count - (sum / count) * (sum / count));
  EXPECT_NEAR(std_dev, c.pressure_noise_std, 0.2 * c.pressure_noise_std);
}

}  // namespace
}  // namespace pneuma
