// The parametric pressure model (docs/physics.md: "Parametric pressure model"): derivatives of
// the rate and of the exact step, the exact step against a fine RK4 of the
// rate, and unconditional stability of the exact step.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "fmt/format.h"
#include "pneuma/models/parametric.h"

namespace pneuma {
namespace {

// Pressures in MPa, as in the planning problems.
constexpr double kPc = 0.62, kPr = 0.101325;

template <class F>
long double CentralDiff(const F& f, long double x, long double h) {
  auto d = [&](long double hh) { return (f(x + hh) - f(x - hh)) / (2.0L * hh); };
  return (4.0L * d(0.5L * h) - d(h)) / 3.0L;
}
// First derivatives carried in long double, so that central differences of
// them resolve the second derivatives to far better than 1e-6.
using DualL = Eigen::AutoDiffScalar<Eigen::Matrix<long double, 2, 1>>;
DualL SeedL(long double v, int i) { return DualL(v, 2, i); }

// A moving, leaking cylinder: nonzero volume terms.
ParametricParams MovingParams() {
  ParametricParams c;
  c.c5 = 0.01;
  c.c6 = 0.05;
  return c;
}

struct Case {
  const char* name;
  ParametricParams c;
  ActuatorInputs in;
};

std::vector<Case> Cases() {
  std::vector<Case> cases;
  cases.push_back({"volume-locked", ParametricParams{}, ActuatorInputs{}});
  ActuatorInputs filling;
  filling.v = 6e-6;
  filling.v_dot = 1e-6;  // 1 cm^3/s
  cases.push_back({"moving, growing", MovingParams(), filling});
  ActuatorInputs shrinking;
  shrinking.v = 4e-6;
  shrinking.v_dot = -3e-6;
  cases.push_back({"moving, shrinking", MovingParams(), shrinking});
  return cases;
}

double Lambda(const ParametricParams& c, double u, const ActuatorInputs& in) {
  const double tau = 1.0 + c.c6 * in.v * 1e6;
  return (RelaxationRate(c, u) - c.c5 * in.v_dot * 1e6) / tau;
}

// p_inf of the spec, written out independently of ParametricExactStep.
double SteadyOfStep(const ParametricParams& c, double u, const ActuatorInputs& in) {
  const double tau = 1.0 + c.c6 * in.v * 1e6;
  return SteadyPressure(c, u, kPc, kPr) * RelaxationRate(c, u) / (tau * Lambda(c, u, in));
}

double Rk4Rate(const ParametricParams& c, double p, double u, const ActuatorInputs& in, double t, int n) {
  const double h = t / n;
  auto f = [&](double x) { return ParametricPressureRate(c, x, u, in, kPc, kPr); };
  for (int i = 0; i < n; ++i) {
    const double k1 = f(p), k2 = f(p + 0.5 * h * k1), k3 = f(p + 0.5 * h * k2), k4 = f(p + h * k3);
    p += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return p;
}

TEST(ParametricDerivatives, RateMatchesCentralDifferences) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> p_dist(0.0, 0.8), u_dist(-2.0, 2.0);
  for (const Case& k : Cases()) {
    for (int i = 0; i < 200; ++i) {
      const double p = p_dist(rng), u = u_dist(rng);
      const Dual<2> f = ParametricPressureRate(k.c, SeedDual<2>(p, 0), SeedDual<2>(u, 1), k.in, kPc, kPr);
      EXPECT_DOUBLE_EQ(f.value(), ParametricPressureRate(k.c, p, u, k.in, kPc, kPr));
      const double fd_p = static_cast<double>(CentralDiff(
          [&](long double x) { return ParametricPressureRate<long double>(k.c, x, u, k.in, kPc, kPr); }, p, 1e-6L));
      const double fd_u = static_cast<double>(CentralDiff(
          [&](long double x) { return ParametricPressureRate<long double>(k.c, p, x, k.in, kPc, kPr); }, u, 1e-6L));
      EXPECT_NEAR(f.derivatives()(0), fd_p, 1e-8 * std::abs(fd_p)) << k.name << " p=" << p << " u=" << u;
      EXPECT_NEAR(f.derivatives()(1), fd_u, 1e-8 * std::abs(fd_u) + 1e-12) << k.name << " p=" << p << " u=" << u;
    }
  }
}

// dt = 1e-7 s keeps lam*dt under the 1e-5 switch for most commands: the series branch.
const double kDts[] = {1e-7, 5e-3, 0.1, 1.0};

TEST(ParametricDerivatives, ExactStepMatchesCentralDifferences) {
  std::mt19937 rng(43);
  std::uniform_real_distribution<double> p_dist(0.0, 0.8), u_dist(-2.0, 2.0);
  int series_points = 0;
  for (const Case& k : Cases()) {
    for (double dt : kDts) {
      for (int i = 0; i < 100; ++i) {
        const double p = p_dist(rng), u = u_dist(rng);
        const double x = Lambda(k.c, u, k.in) * dt;
        if (std::abs(x / 1e-5 - 1.0) < 1e-3) continue;  // FD would straddle the series switch
        if (std::abs(x) <= 1e-5) ++series_points;
        const Dual<2> f = ParametricExactStep(k.c, SeedDual<2>(p, 0), SeedDual<2>(u, 1), k.in, kPc, kPr, dt);
        EXPECT_DOUBLE_EQ(f.value(), ParametricExactStep(k.c, p, u, k.in, kPc, kPr, dt));
        const double fd_p = static_cast<double>(CentralDiff(
            [&](long double y) { return ParametricExactStep<long double>(k.c, y, u, k.in, kPc, kPr, dt); }, p,
            1e-6L));
        const double fd_u = static_cast<double>(CentralDiff(
            [&](long double y) { return ParametricExactStep<long double>(k.c, p, y, k.in, kPc, kPr, dt); }, u,
            1e-6L));
        const std::string where = std::string(k.name) + " dt=" + std::to_string(dt) + " p=" + std::to_string(p) +
                                  " u=" + std::to_string(u);
        // d/dp = exp(-lam dt) is in [0, 1]; the floor covers its underflow at long dt.
        EXPECT_NEAR(f.derivatives()(0), fd_p, 1e-8 * std::abs(fd_p) + 1e-13) << where;
        EXPECT_NEAR(f.derivatives()(0), std::exp(-x), 1e-13 + 1e-13 * std::exp(-x)) << where;
        EXPECT_NEAR(f.derivatives()(1), fd_u, 1e-7 * std::abs(fd_u) + 1e-12) << where;
      }
    }
  }
  EXPECT_GT(series_points, 50);  // the small-x branch was exercised
}

TEST(ParametricDerivatives, ExactStepSecondDerivativesMatchDifferencesOfFirst) {
  std::mt19937 rng(44);
  std::uniform_real_distribution<double> p_dist(0.0, 0.8), u_dist(-1.0, 1.0);
  for (const Case& k : Cases()) {
    for (double dt : kDts) {
      for (int i = 0; i < 40; ++i) {
        const double p = p_dist(rng), u = u_dist(rng);
        const double x = Lambda(k.c, u, k.in) * dt;
        if (std::abs(x / 1e-5 - 1.0) < 1e-2) continue;
        const Dual2<2> f = ParametricExactStep(k.c, SeedDual2<2>(p, 0), SeedDual2<2>(u, 1), k.in, kPc, kPr, dt);
        auto grad = [&](long double pp, long double uu, int a) {
          return ParametricExactStep(k.c, SeedL(pp, 0), SeedL(uu, 1), k.in, kPc, kPr, dt).derivatives()(a);
        };
        const Dual<2> g = ParametricExactStep(k.c, SeedDual<2>(p, 0), SeedDual<2>(u, 1), k.in, kPc, kPr, dt);
        for (int a = 0; a < 2; ++a)
          EXPECT_NEAR(f.value().derivatives()(a), g.derivatives()(a), 1e-10 * std::abs(g.derivatives()(a)) + 1e-300);
        Eigen::Matrix2d H, Hfd;
        for (int a = 0; a < 2; ++a)
          for (int b = 0; b < 2; ++b) H(a, b) = f.derivatives()(a).derivatives()(b);
        for (int a = 0; a < 2; ++a) {
          Hfd(a, 0) = static_cast<double>(CentralDiff([&](long double y) { return grad(y, u, a); }, p, 1e-6L));
          Hfd(a, 1) = static_cast<double>(CentralDiff([&](long double y) { return grad(p, y, a); }, u, 1e-6L));
        }
        EXPECT_EQ(H(0, 0), 0.0);  // linear in p
        EXPECT_NEAR(H(0, 1), H(1, 0), 1e-12 * std::abs(H(0, 1)) + 1e-300);
        const double scale = Hfd.cwiseAbs().maxCoeff();
        for (int a = 0; a < 2; ++a)
          for (int b = 0; b < 2; ++b)
            EXPECT_NEAR(H(a, b), Hfd(a, b), 1e-6 * std::abs(Hfd(a, b)) + 1e-9 * scale + 1e-300)
                << k.name << " dt=" << dt << " p=" << p << " u=" << u << " H(" << a << "," << b << ")";
      }
    }
  }
}

TEST(ParametricExactStep, EqualsFineRk4OfTheRate) {
  std::mt19937 rng(45);
  std::uniform_real_distribution<double> p_dist(0.05, 0.75), u_dist(-1.0, 1.0);
  double worst = 0;
  for (const Case& k : Cases()) {
    for (double dt : {1e-4, 5e-3, 0.05, 0.3, 1.0}) {
      for (int i = 0; i < 20; ++i) {
        const double p = p_dist(rng), u = (i == 0) ? 5.0 : (i == 1 ? -5.0 : u_dist(rng));
        const double exact = ParametricExactStep(k.c, p, u, k.in, kPc, kPr, dt);
        // Substep so that lam*h <= 1e-3: RK4 truncation ~ (lam h)^5 / 120 per step.
        const int n = std::max(100, static_cast<int>(std::ceil(Lambda(k.c, u, k.in) * dt / 1e-3)));
        const double rk4 = Rk4Rate(k.c, p, u, k.in, dt, n);
        const double rel = std::abs(exact - rk4) / std::abs(rk4);
        worst = std::max(worst, rel);
        EXPECT_LT(rel, 1e-9) << k.name << " dt=" << dt << " p=" << p << " u=" << u;
      }
    }
  }
  RecordProperty("worst_relative_error", fmt::format("{:.4g}", worst));
}

TEST(ParametricExactStep, ContinuousAcrossSeriesSwitch) {
  for (const Case& k : Cases()) {
    const double u = 0.2, p = 0.3;
    const double lam = Lambda(k.c, u, k.in);
    const double below = ParametricExactStep(k.c, p, u, k.in, kPc, kPr, 1e-5 / lam * (1 - 1e-9));
    const double above = ParametricExactStep(k.c, p, u, k.in, kPc, kPr, 1e-5 / lam * (1 + 1e-9));
    const double rate = ParametricPressureRate(k.c, p, u, k.in, kPc, kPr);
    // The two branches differ by less than round-off beyond the dt change itself.
    EXPECT_NEAR(above - below, rate * 2e-9 * 1e-5 / lam, 1e-14) << k.name;
  }
}

TEST(ParametricExactStep, StableAndMonotoneForLongSteps) {
  for (const Case& k : Cases()) {
    for (double dt : {0.005, 0.05, 0.2, 0.5, 1.0}) {
      for (double u = -5.0; u <= 5.0; u += 0.05) {
        const double p_inf = SteadyOfStep(k.c, u, k.in);
        ASSERT_GT(Lambda(k.c, u, k.in), 0.0);
        const Dual<1> contraction = ParametricExactStep(k.c, SeedDual<1>(0.3, 0), Dual<1>(u), k.in, kPc, kPr, dt);
        EXPECT_GE(contraction.derivatives()(0), 0.0);
        EXPECT_LT(contraction.derivatives()(0), 1.0);
        for (double p0 : {0.0, 0.101325, 0.4, 0.62, 0.9}) {
          double p = p0;
          for (int s = 0; s < 50; ++s) {
            const double next = ParametricExactStep(k.c, p, u, k.in, kPc, kPr, dt);
            ASSERT_TRUE(std::isfinite(next));
            // No overshoot: next lies between p and p_inf (up to round-off).
            const double tol = 1e-12;
            ASSERT_LE(next, std::max(p, p_inf) + tol) << k.name << " dt=" << dt << " u=" << u << " p0=" << p0;
            ASSERT_GE(next, std::min(p, p_inf) - tol) << k.name << " dt=" << dt << " u=" << u << " p0=" << p0;
            ASSERT_LE(std::abs(next - p_inf), std::abs(p - p_inf) + tol);
            p = next;
          }
          // Bounded by the reservoirs when the volume terms are absent.
          if (k.c.c5 == 0 && k.c.c6 == 0) {
            EXPECT_GE(p_inf, kPr - 1e-12);
            EXPECT_LE(p_inf, kPc + 1e-12);
          }
          if (dt >= 0.2) {
            EXPECT_NEAR(p, p_inf, 1e-6) << k.name << " dt=" << dt << " u=" << u;
          }
        }
      }
    }
  }
}

}  // namespace
}  // namespace pneuma
