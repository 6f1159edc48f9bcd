// Thin-plate chamber dynamics (docs/physics.md: "Chamber pressure dynamics"): derivatives of
// the pressure rate in every flow regime of both ports, steady states, the
// step-response figures of section 3, and RK4 substep convergence.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "fmt/format.h"
#include "pneuma/models/chamber.h"

namespace pneuma {
namespace {

template <class F>
long double CentralDiff(const F& f, long double x, long double h) {
  auto d = [&](long double hh) { return (f(x + hh) - f(x - hh)) / (2.0L * hh); };
  return (4.0L * d(0.5L * h) - d(h)) / 3.0L;
}

// n classical RK4 steps of the chamber ODE over [0, t] with u and inputs held.
double Rk4(const ThinPlateChamber& m, double p, double u, const ActuatorInputs& in, double t, int n) {
  const double h = t / n;
  auto f = [&](double x) { return m.PressureRate(x, u, in); };
  for (int i = 0; i < n; ++i) {
    const double k1 = f(p), k2 = f(p + 0.5 * h * k1), k3 = f(p + 0.5 * h * k2), k4 = f(p + h * k3);
    p += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return p;
}

// Zero of the net mass flow (strictly decreasing in p) by bisection [Pa].
double SteadyState(const ThinPlateChamber& m, double u, const ActuatorInputs& in) {
  double lo = 0.5 * in.p_r, hi = 1.5 * in.p_c;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mid == lo || mid == hi) break;  // bracket down to adjacent doubles
    (m.NetMassFlow(mid, u, in) > 0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// Time for the step response from p0 to cover `fraction` of the way to its
// steady state [s], from an RK4 run with step h (linear interpolation).
double RiseTime(const ThinPlateChamber& m, double p0, double u, const ActuatorInputs& in, double fraction = 0.9,
                double h = 1e-5, double t_max = 10.0) {
  const double target = p0 + fraction * (SteadyState(m, u, in) - p0);
  double p = p0;
  for (double t = 0; t < t_max; t += h) {
    const double pn = Rk4(m, p, u, in, h, 1);
    if ((pn - target) * (p - target) <= 0) return t + h * (target - p) / (pn - p);
    p = pn;
  }
  return NAN;
}

ThinPlateChamber DefaultChamber() { return ThinPlateChamber(ThinPlateParams{}); }

// ---------------------------------------------------------------- derivatives

struct PressureBand {
  const char* name;
  double lo, hi;  // [Pa]
};

// Intervals of chamber pressure in which each port sits in one flow regime
// (supply port: p_c -> p; exhaust port: p -> p_r), away from the boundaries.
std::vector<PressureBand> RegimeBands(const FlowConstants& c, const ActuatorInputs& in) {
  const double th = c.theta, d = c.delta, pc = in.p_c, pr = in.p_r;
  return {
      {"supply choked, exhaust choked", pr * th * 1.02, pc / th * 0.98},
      {"supply choked, exhaust subsonic", pr / (1 - d) * 1.02, pr * th * 0.98},
      {"supply subsonic, exhaust choked", pc / th * 1.02, pc * (1 - d) * 0.99},
      {"supply band, exhaust choked", pc * (1 - 0.95 * d), pc * (1 - 0.05 * d)},
      {"exhaust band, supply choked", pr / (1 - 0.05 * d), pr / (1 - 0.95 * d)},
      {"supply reversed band", pc / (1 - 0.05 * d), pc / (1 - 0.95 * d)},
      {"supply reversed subsonic", pc / (1 - d) * 1.02, pc * th * 0.98},
      {"supply reversed choked", pc * th * 1.02, pc * th * 1.3},
      {"exhaust reversed band", pr * (1 - 0.95 * d), pr * (1 - 0.05 * d)},
      {"exhaust reversed subsonic", pr / th * 1.02, pr * (1 - d) * 0.98},
      {"exhaust reversed choked", pr / th * 0.5, pr / th * 0.98},
  };
}

TEST(ChamberDerivatives, PressureRateMatchesCentralDifferencesInEveryRegime) {
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  double worst = 0;
  for (double a_seal : {0.0, 1e-8}) {
    ThinPlateParams params;
    params.a_seal = a_seal;
    const ThinPlateChamber m(params);
    std::vector<ActuatorInputs> inputs(3);
    inputs[1].v = 8e-6;
    inputs[1].v_dot = 2e-5;
    inputs[2].v = 3e-6;
    inputs[2].v_dot = -1e-5;
    inputs[2].p_c = 585e3;
    inputs[2].p_r = 98e3;
    for (const ActuatorInputs& in : inputs) {
      for (const PressureBand& b : RegimeBands(m.flow(), in)) {
        for (int k = 0; k < 12; ++k) {
          const double p = b.lo + (b.hi - b.lo) * unit(rng);
          const double u = -1.5 + 3.0 * unit(rng);
          const Dual<2> f = m.PressureRate(SeedDual<2>(p, 0), SeedDual<2>(u, 1), in);
          EXPECT_DOUBLE_EQ(f.value(), m.PressureRate(p, u, in));
          const double fd_p = static_cast<double>(CentralDiff(
              [&](long double x) { return m.PressureRate<long double>(x, u, in); }, p, 1e-6L * p));
          const double fd_u = static_cast<double>(CentralDiff(
              [&](long double x) { return m.PressureRate<long double>(p, x, in); }, u, 1e-6L));
          const double fd[2] = {fd_p, fd_u};
          for (int i = 0; i < 2; ++i) {
            // Both ports choked and v_dot = 0 make d/dp exactly zero: the floor covers that.
            const double err = std::abs(f.derivatives()(i) - fd[i]) / (std::abs(fd[i]) + 1e-9);
            worst = std::max(worst, err);
            EXPECT_LT(err, 1e-7) << b.name << " a_seal=" << a_seal << " d/d" << (i ? "u" : "p") << " p=" << p
                                 << " u=" << u << " ad=" << f.derivatives()(i) << " fd=" << fd[i];
          }
        }
      }
    }
  }
  RecordProperty("worst_relative_error", fmt::format("{:.4g}", worst));
}

// --------------------------------------------------------------- steady state

TEST(ChamberSteadyState, NetFlowStrictlyDecreasingInPressure) {
  for (double a_seal : {0.0, 1e-8}) {
    ThinPlateParams params;
    params.a_seal = a_seal;
    const ThinPlateChamber m(params);
    const ActuatorInputs in;
    for (double u : {-5.0, -0.5, -0.1, 0.0, 0.05, 0.3, 5.0}) {
      double prev = m.NetMassFlow(0.6 * in.p_r, u, in);
      for (int i = 1; i <= 4000; ++i) {
        const double p = 0.6 * in.p_r + (1.3 * in.p_c - 0.6 * in.p_r) * i / 4000.0;
        const double q = m.NetMassFlow(p, u, in);
        ASSERT_LT(q, prev) << "u=" << u << " p=" << p;
        // The local rate d p_dot / d p is negative (stable) at every grid point.
        ASSERT_LT(m.PressureRate(SeedDual<1>(p, 0), Dual<1>(u), in).derivatives()(0), 0.0);
        prev = q;
      }
    }
  }
}

TEST(ChamberSteadyState, OdeSettlesWhereNetMassFlowVanishes) {
  const ThinPlateChamber m = DefaultChamber();
  const ActuatorInputs in;
  for (double u : {-5.0, -0.15, -0.05, 0.0, 0.08, 5.0}) {
    const double p_ss = SteadyState(m, u, in);
    EXPECT_GT(p_ss, in.p_r);
    EXPECT_LT(p_ss, in.p_c);
    EXPECT_GT(m.NetMassFlow(p_ss * (1 - 1e-12), u, in), 0.0);
    EXPECT_LT(m.NetMassFlow(p_ss * (1 + 1e-12), u, in), 0.0);
    for (double p0 : {in.p_r, in.p_c}) {
      const double p_end = Rk4(m, p0, u, in, 6.0, 60000);
      EXPECT_NEAR(p_end, p_ss, 1e-6 * p_ss) << "u=" << u << " from " << p0;
    }
  }
}

TEST(ChamberSteadyState, SweepsFromRoomToSupplyOverNarrowCommandRange) {
  const ThinPlateChamber m = DefaultChamber();
  const ActuatorInputs in;
  const double span = in.p_c - in.p_r;
  const double at_m02 = SteadyState(m, -0.2, in), at_0 = SteadyState(m, 0.0, in), at_p02 = SteadyState(m, 0.2, in);
  std::printf("steady state: u=-0.2 -> %.1f Pa, u=0 -> %.1f Pa, u=+0.2 -> %.1f Pa\n", at_m02, at_0, at_p02);
  RecordProperty("steady_state_u0_Pa", fmt::format("{:.4g}", at_0));
  EXPECT_NEAR(at_0, 500e3, 0.15 * 500e3);
  EXPECT_LT(at_m02 - in.p_r, 0.05 * span);
  EXPECT_LT(in.p_c - at_p02, 0.05 * span);
  // The transition happens inside the range: still far from both ends at -0.05 V.
  const double at_m005 = SteadyState(m, -0.05, in);
  EXPECT_GT(at_m005 - in.p_r, 0.1 * span);
  EXPECT_GT(in.p_c - at_m005, 0.1 * span);
  // Monotone in the command.
  double prev = 0;
  for (double u = -5.0; u <= 5.0; u += 0.01) {
    const double p = SteadyState(m, u, in);
    EXPECT_GE(p, prev) << "u=" << u;
    prev = p;
  }
}

// ------------------------------------------------------ step-response figures

TEST(ChamberStepResponse, RiseTimesOfTheSpec) {
  const ThinPlateChamber m = DefaultChamber();
  const ActuatorInputs in;  // volume-locked 5 cm^3, v_dot = 0
  ASSERT_EQ(in.v, 5e-6);
  const double fill = RiseTime(m, in.p_r, 5.0, in);
  const double vent = RiseTime(m, in.p_c, -5.0, in);
  const double down0 = RiseTime(m, in.p_c, 0.0, in);
  const double up0 = RiseTime(m, in.p_r, 0.0, in);
  std::printf("90%% rise: fill %.2f ms, vent %.2f ms, u=0 down from p_c %.3f s, up from p_r %.3f s\n", fill * 1e3,
              vent * 1e3, down0, up0);
  RecordProperty("fill_ms", fmt::format("{:.4g}", fill * 1e3));
  RecordProperty("vent_ms", fmt::format("{:.4g}", vent * 1e3));
  RecordProperty("u0_down_s", fmt::format("{:.4g}", down0));
  RecordProperty("u0_up_s", fmt::format("{:.4g}", up0));
  EXPECT_NEAR(fill, 26e-3, 0.15 * 26e-3);
  EXPECT_NEAR(vent, 44e-3, 0.15 * 44e-3);
  EXPECT_NEAR(down0, 0.36, 0.15 * 0.36);
  EXPECT_NEAR(up0, 0.6, 0.15 * 0.6);
  // The figure is converged in the RK4 step.
  EXPECT_NEAR(RiseTime(m, in.p_r, 5.0, in, 0.9, 2e-6), fill, 1e-5);
}

// ------------------------------------------------------------ RK4 convergence

TEST(ChamberRk4, FourthOrderConvergenceInSmoothRegime) {
  const ThinPlateChamber m = DefaultChamber();
  const ActuatorInputs in;
  // Supply subsonic and exhaust choked over the whole step: p in (328, 617) kPa.
  const double p0 = 340e3, u = 0.1, dt = 0.02;
  const double ref = Rk4(m, p0, u, in, dt, 1 << 14);
  ASSERT_GT(ref, in.p_c / m.flow().theta * 1.01);
  ASSERT_LT(ref, in.p_c * (1 - m.flow().delta));
  ASSERT_GT(ref - p0, 30e3);  // a real transient, not a near-steady state
  std::vector<double> err;
  for (int n : {2, 4, 8, 16}) err.push_back(std::abs(Rk4(m, p0, u, in, dt, n) - ref));
  std::string ratios;
  for (size_t i = 0; i + 1 < err.size(); ++i) ratios += fmt::format(" {:.3f}", err[i] / err[i + 1]);
  std::printf("RK4 substep halving error ratios:%s\n", ratios.c_str());
  RecordProperty("error_ratios", ratios);
  for (size_t i = 0; i + 1 < err.size(); ++i) {
    const double ratio = err[i] / err[i + 1];
    EXPECT_GT(ratio, 13.0) << "halving " << i;
    EXPECT_LT(ratio, 19.0) << "halving " << i;
  }
  EXPECT_GT(err.back(), 1e3 * 1e-16 * ref);  // still above round-off, so the ratios mean something
}

}  // namespace
}  // namespace pneuma
