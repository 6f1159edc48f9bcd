// Thin-plate flow function and valve port areas (docs/physics.md: "Thin-plate orifice flow", "Valve port areas"):
// AutoDiff derivatives against central differences in every flow regime, C^1
// continuity at every branch boundary, the band regularization, and the
// orifice sanity figures.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "fmt/format.h"
#include "pneuma/models/thin_plate.h"
#include "pneuma/models/valve.h"

namespace pneuma {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Central difference with one Richardson extrapolation, in long double.
template <class F>
long double CentralDiff(const F& f, long double x, long double h) {
  auto d = [&](long double hh) { return (f(x + hh) - f(x - hh)) / (2.0L * hh); };
  return (4.0L * d(0.5L * h) - d(h)) / 3.0L;
}

// Same, on a double-valued function (for second derivatives from Dual gradients).
template <class F>
double CentralDiffD(const F& f, double x, double h) {
  auto d = [&](double hh) { return (f(x + hh) - f(x - hh)) / (2.0 * hh); };
  return (4.0 * d(0.5 * h) - d(h)) / 3.0;
}

FlowConstants DefaultFlow() { return FlowConstants::FromGas(GasConstants{}, 0.005); }

enum class Regime { kChoked, kSubsonic, kBand };

const char* Name(Regime r) {
  switch (r) {
    case Regime::kChoked: return "choked";
    case Regime::kSubsonic: return "subsonic";
    case Regime::kBand: return "band";
  }
  return "?";
}

// A point (p_u, p_d) with p_u > p_d in the regime, away from its boundaries
// by `margin` (relative, in y = 1 - p_d/p_u); reversed swaps the two.
struct FlowPoint {
  double pu, pd;
};
FlowPoint Sample(const FlowConstants& c, Regime r, bool reversed, std::mt19937& rng, double margin) {
  const double y_choke = 1.0 - 1.0 / c.theta;
  double y_lo = 0, y_hi = 0;
  switch (r) {
    case Regime::kChoked: y_lo = y_choke * (1 + margin); y_hi = 0.85; break;
    case Regime::kSubsonic: y_lo = c.delta * (1 + margin); y_hi = y_choke * (1 - margin); break;
    case Regime::kBand: y_lo = c.delta * margin; y_hi = c.delta * (1 - margin); break;
  }
  std::uniform_real_distribution<double> pu_dist(1.0e5, 7.0e5), y_dist(y_lo, y_hi);
  const double pu = pu_dist(rng), y = y_dist(rng);
  FlowPoint pt{pu, (1.0 - y) * pu};
  if (reversed) std::swap(pt.pu, pt.pd);
  return pt;
}

bool InRegime(const FlowConstants& c, Regime r, double pu, double pd) {
  const double hi = std::max(pu, pd), lo = std::min(pu, pd);
  const double y = 1.0 - lo / hi;
  switch (r) {
    case Regime::kChoked: return hi > c.theta * lo;
    case Regime::kSubsonic: return hi <= c.theta * lo && y >= c.delta;
    case Regime::kBand: return y < c.delta;
  }
  return false;
}

TEST(FlowConstants, MatchSpecValues) {
  const FlowConstants c = DefaultFlow();
  EXPECT_NEAR(c.theta, 1.893, 1e-3);
  EXPECT_NEAR(c.alpha, 6.60e-3, 0.01e-3);
  EXPECT_NEAR(c.beta, 1.709e-3, 0.001e-3);
  // The band polynomial matches h(delta) and h'(delta).
  const Dual<1> h = SubsonicShape(c.kappa, SeedDual<1>(c.delta, 0));
  const double d = c.delta;
  EXPECT_NEAR(c.band_a1 * d + c.band_a3 * d * d * d, h.value(), 1e-14);
  EXPECT_NEAR(c.band_a1 + 3 * c.band_a3 * d * d, h.derivatives()(0), 1e-12 * std::abs(h.derivatives()(0)));
}

TEST(FlowConstants, RejectBandOutsideSubsonicBranch) {
  EXPECT_THROW(FlowConstants::FromGas(GasConstants{}, 0.0), std::invalid_argument);
  EXPECT_THROW(FlowConstants::FromGas(GasConstants{}, 0.5), std::invalid_argument);  // y_choke ~ 0.472
  GasConstants bad;
  bad.kappa = 1.0;
  EXPECT_THROW(FlowConstants::FromGas(bad, 0.005), std::invalid_argument);
}

TEST(FlowDerivatives, MatchCentralDifferencesInEveryRegime) {
  const FlowConstants c = DefaultFlow();
  std::mt19937 rng(20240611);
  double worst = 0;
  for (Regime r : {Regime::kChoked, Regime::kSubsonic, Regime::kBand}) {
    for (bool reversed : {false, true}) {
      for (int k = 0; k < 40; ++k) {
        const FlowPoint pt = Sample(c, r, reversed, rng, 0.02);
        ASSERT_TRUE(InRegime(c, r, pt.pu, pt.pd));
        const Dual<2> f = Flow(c, SeedDual<2>(pt.pu, 0), SeedDual<2>(pt.pd, 1));
        EXPECT_DOUBLE_EQ(f.value(), Flow(c, pt.pu, pt.pd));
        EXPECT_EQ(f.value() > 0, !reversed) << Name(r);
        const long double hu = 1e-6L * pt.pu, hd = 1e-6L * pt.pd;
        const long double fd_u = CentralDiff(
            [&](long double x) { return Flow<long double>(c, x, pt.pd); }, pt.pu, hu);
        const long double fd_d = CentralDiff(
            [&](long double x) { return Flow<long double>(c, pt.pu, x); }, pt.pd, hd);
        const double fd[2] = {static_cast<double>(fd_u), static_cast<double>(fd_d)};
        const double scale = std::abs(fd[0]) + std::abs(fd[1]);
        for (int i = 0; i < 2; ++i) {
          const double err = std::abs(f.derivatives()(i) - fd[i]);
          EXPECT_LE(err, 1e-8 * std::abs(fd[i]) + 1e-14 * scale)
              << Name(r) << (reversed ? " reversed" : "") << " d/d" << (i ? "pd" : "pu") << " at pu=" << pt.pu
              << " pd=" << pt.pd << " ad=" << f.derivatives()(i) << " fd=" << fd[i];
          worst = std::max(worst, err / (std::abs(fd[i]) + 1e-14 * scale));
        }
      }
    }
  }
  RecordProperty("worst_relative_error", fmt::format("{:.4g}", worst));
}

TEST(FlowDerivatives, SecondDerivativesMatchDifferencesOfFirst) {
  const FlowConstants c = DefaultFlow();
  std::mt19937 rng(7);
  for (Regime r : {Regime::kChoked, Regime::kSubsonic, Regime::kBand}) {
    for (bool reversed : {false, true}) {
      for (int k = 0; k < 20; ++k) {
        const FlowPoint pt = Sample(c, r, reversed, rng, 0.2);
        const Dual2<2> f = Flow(c, SeedDual2<2>(pt.pu, 0), SeedDual2<2>(pt.pd, 1));
        // Value and gradient of the nested type agree with the first-order type.
        const Dual<2> g = Flow(c, SeedDual<2>(pt.pu, 0), SeedDual<2>(pt.pd, 1));
        EXPECT_DOUBLE_EQ(Value(f), g.value());
        for (int i = 0; i < 2; ++i)
          EXPECT_NEAR(f.value().derivatives()(i), g.derivatives()(i), 1e-13 * std::abs(g.derivatives()(i)) + 1e-30);
        double H[2][2];
        for (int i = 0; i < 2; ++i)
          for (int j = 0; j < 2; ++j) H[i][j] = f.derivatives()(i).derivatives()(j);
        EXPECT_NEAR(H[0][1], H[1][0], 1e-10 * (std::abs(H[0][1]) + 1e-30));
        const double step[2] = {1e-5 * pt.pu, 1e-5 * pt.pd};
        double Hmax = 0;
        double Hfd[2][2];
        for (int j = 0; j < 2; ++j) {
          for (int i = 0; i < 2; ++i) {
            Hfd[i][j] = CentralDiffD(
                [&](double x) {
                  const Dual<2> gx = (j == 0) ? Flow(c, SeedDual<2>(x, 0), SeedDual<2>(pt.pd, 1))
                                              : Flow(c, SeedDual<2>(pt.pu, 0), SeedDual<2>(x, 1));
                  return gx.derivatives()(i);
                },
                j == 0 ? pt.pu : pt.pd, step[j]);
            Hmax = std::max(Hmax, std::abs(Hfd[i][j]));
          }
        }
        for (int i = 0; i < 2; ++i)
          for (int j = 0; j < 2; ++j)
            EXPECT_LE(std::abs(H[i][j] - Hfd[i][j]), 1e-6 * std::abs(Hfd[i][j]) + 1e-12 * Hmax)
                << Name(r) << (reversed ? " reversed" : "") << " H(" << i << "," << j << ") at pu=" << pt.pu
                << " pd=" << pt.pd << " ad=" << H[i][j] << " fd=" << Hfd[i][j];
      }
    }
  }
}

// Value and gradient of phi on both sides of a boundary p_d = ratio * p_u,
// a relative distance eps away from it (so dpd = 2 eps ratio p_u apart).
struct Sides {
  Dual<2> below, above;
  double dpd;
};
Sides AcrossRatio(const FlowConstants& c, double pu, double ratio, double eps) {
  return {Flow(c, SeedDual<2>(pu, 0), SeedDual<2>(ratio * (1 - eps) * pu, 1)),
          Flow(c, SeedDual<2>(pu, 0), SeedDual<2>(ratio * (1 + eps) * pu, 1)), 2 * eps * ratio * pu};
}

// C^1 across the boundary: the value jump, net of the change the slope explains
// over dpd, is below value_tol * vscale; the gradients differ by less than
// slope_tol * gscale.
void ExpectC1(const Sides& s, double vscale, double gscale, const std::string& where, double value_tol = 1e-10,
              double slope_tol = 1e-6) {
  const double slope = 0.5 * (s.below.derivatives()(1) + s.above.derivatives()(1));
  const double jump = s.above.value() - s.below.value() - slope * s.dpd;
  EXPECT_LE(std::abs(jump), value_tol * vscale) << where << ": value jump " << jump;
  for (int i = 0; i < 2; ++i) {
    const double a = s.below.derivatives()(i), b = s.above.derivatives()(i);
    EXPECT_LE(std::abs(a - b), slope_tol * gscale) << where << " slope " << i << ": " << a << " vs " << b;
  }
}

TEST(FlowContinuity, ValueAndSlopeContinuousAtBandEdge) {
  const FlowConstants c = DefaultFlow();
  for (double pu : {1.2e5, 3.0e5, 6.2e5}) {
    // p_d = (1 - delta) p_u is the edge y = delta; 1e-10 either side.
    const Sides s = AcrossRatio(c, pu, 1.0 - c.delta, 1e-10);
    const double vscale = std::abs(s.above.value()), gscale = s.above.derivatives().norm();
    ExpectC1(s, vscale, gscale, "band edge");
    // The two sides really are evaluated by different branches.
    EXPECT_NE(Flow(c, pu, (1 - c.delta) * (1 + 1e-10) * pu), ExactFlow(c, pu, (1 - c.delta) * (1 + 1e-10) * pu));
    EXPECT_EQ(Flow(c, pu, (1 - c.delta) * (1 - 1e-10) * pu), ExactFlow(c, pu, (1 - c.delta) * (1 - 1e-10) * pu));
    // Reversed flow, mirrored edge: p_u = (1 - delta) p_d, swapping the roles.
    const double pd = pu;
    const Dual<2> lo = Flow(c, SeedDual<2>((1 - c.delta) * (1 - 1e-10) * pd, 0), SeedDual<2>(pd, 1));
    const Dual<2> hi = Flow(c, SeedDual<2>((1 - c.delta) * (1 + 1e-10) * pd, 0), SeedDual<2>(pd, 1));
    const double jump = hi.value() - lo.value() - 0.5 * (lo.derivatives()(0) + hi.derivatives()(0)) *
                                                      (2e-10 * (1 - c.delta) * pd);
    EXPECT_LE(std::abs(jump), 1e-10 * vscale) << "reversed band edge";
    EXPECT_LE((lo.derivatives() - hi.derivatives()).norm(), 1e-6 * gscale) << "reversed band edge";
  }
}

TEST(FlowContinuity, ValueAndSlopeContinuousAtChokeBoundary) {
  const FlowConstants c = DefaultFlow();
  for (double pu : {2.0e5, 6.2e5}) {
    const Sides s = AcrossRatio(c, pu, 1.0 / c.theta, 1e-9);
    ExpectC1(s, c.beta * pu, c.beta, "choke boundary");
    // Choked on the low side: no dependence on p_d, and the subsonic slope
    // tends to zero at the boundary (the flow is maximal there).
    EXPECT_EQ(s.below.derivatives()(1), 0.0);
    EXPECT_NEAR(s.above.derivatives()(1), 0.0, 1e-6 * c.beta);
    EXPECT_NEAR(s.below.value(), c.beta * pu, 1e-12 * c.beta * pu);
    EXPECT_NEAR(s.above.value(), c.beta * pu, 1e-10 * c.beta * pu);
  }
}

TEST(FlowContinuity, ValueAndSlopeContinuousThroughZeroFlow) {
  const FlowConstants c = DefaultFlow();
  const double g0 = c.alpha * c.band_a1;  // |d phi / d p| at zero flow
  for (double p : {1.01325e5, 4.0e5}) {
    const Sides s = AcrossRatio(c, p, 1.0, 1e-10);
    ExpectC1(s, g0 * p, g0, "p_u = p_d", 1e-16);
    EXPECT_GT(s.below.value(), 0);  // p_d just below p_u: forward flow
    EXPECT_LT(s.above.value(), 0);
    // The regularized slope at zero flow is bounded: d phi/d p_d = -alpha*a1.
    const Dual<2> at = Flow(c, SeedDual<2>(p, 0), SeedDual<2>(p, 1));
    EXPECT_EQ(at.value(), 0.0);
    EXPECT_NEAR(at.derivatives()(1), -g0, 1e-12 * g0);
    EXPECT_NEAR(at.derivatives()(0), g0, 1e-12 * g0);
  }
}

TEST(FlowContinuity, ExactFlowSlopeIsUnboundedAtZeroFlowButRegularizedIsNot) {
  const FlowConstants c = DefaultFlow();
  const double p = 3e5;
  auto exact_slope = [&](double y) {  // central difference of ExactFlow in p_d at y
    const double pd = (1 - y) * p, h = 1e-4 * y * p;
    return (ExactFlow(c, p, pd + h) - ExactFlow(c, p, pd - h)) / (2 * h);
  };
  const double bound = c.alpha * c.band_a1 * 1.0001;
  double reg_max = 0;
  for (double y = 1e-7; y < c.delta; y *= 1.5) {
    const Dual<2> f = Flow(c, SeedDual<2>(p, 0), SeedDual<2>((1 - y) * p, 1));
    reg_max = std::max(reg_max, std::abs(f.derivatives()(1)));
  }
  EXPECT_LE(reg_max, bound);
  EXPECT_GT(std::abs(exact_slope(1e-7)), 50 * bound);
}

TEST(FlowRegularization, EqualsExactOutsideBandAndDiffersInside) {
  const FlowConstants c = DefaultFlow();
  std::mt19937 rng(99);
  for (bool reversed : {false, true}) {
    for (Regime r : {Regime::kChoked, Regime::kSubsonic}) {
      for (int k = 0; k < 200; ++k) {
        const FlowPoint pt = Sample(c, r, reversed, rng, 1e-6);
        EXPECT_EQ(Flow(c, pt.pu, pt.pd), ExactFlow(c, pt.pu, pt.pd)) << pt.pu << " " << pt.pd;
      }
    }
    for (int k = 0; k < 200; ++k) {
      const FlowPoint pt = Sample(c, Regime::kBand, reversed, rng, 0.1);
      const double reg = Flow(c, pt.pu, pt.pd), ex = ExactFlow(c, pt.pu, pt.pd);
      EXPECT_GT(std::abs(reg - ex), 1e-3 * std::abs(ex)) << pt.pu << " " << pt.pd;
      EXPECT_EQ(reg > 0, ex > 0);                 // same direction
      EXPECT_LT(std::abs(reg), std::abs(ex));     // the cubic sits below the concave square root
    }
  }
}

TEST(FlowSanity, ChokedOrificeFiguresOfTheSpec) {
  const FlowConstants c = DefaultFlow();
  auto orifice = [&](double d) { return kPi * d * d / 4.0 * Flow(c, 620e3, 101.3e3); };
  EXPECT_NEAR(orifice(2e-3), 3.33e-3, 0.01 * 3.33e-3);
  EXPECT_NEAR(orifice(1e-3), 8.32e-4, 0.01 * 8.32e-4);
  EXPECT_NEAR(orifice(2e-3), -kPi * 1e-6 * Flow(c, 101.3e3, 620e3), 1e-15);  // antisymmetric
}

TEST(ValveAreas, DerivativesMatchCentralDifferences) {
  const ValveParams v;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u_dist(-5.0, 5.0);
  const double floor = 1e-12 * v.a_max * v.k;
  for (int k = 0; k < 400; ++k) {
    const double u = u_dist(rng);
    const Dual<1> ud = SeedDual<1>(u, 0);
    const Dual<1> ac = SupplyArea(v, ud), ar = ExhaustArea(v, ud);
    const double fd_c = static_cast<double>(
        CentralDiff([&](long double x) { return SupplyArea<long double>(v, x); }, u, 1e-6L));
    const double fd_r = static_cast<double>(
        CentralDiff([&](long double x) { return ExhaustArea<long double>(v, x); }, u, 1e-6L));
    EXPECT_LE(std::abs(ac.derivatives()(0) - fd_c), 1e-8 * std::abs(fd_c) + floor) << "u=" << u;
    EXPECT_LE(std::abs(ar.derivatives()(0) - fd_r), 1e-8 * std::abs(fd_r) + floor) << "u=" << u;
    // Supply opens and exhaust closes as u grows; areas stay in [a_leak, a_leak + a_max].
    EXPECT_GE(ac.derivatives()(0), 0.0);
    EXPECT_LE(ar.derivatives()(0), 0.0);
    EXPECT_GE(ac.value(), v.a_leak);
    EXPECT_LE(ac.value(), v.a_leak + v.a_max);
    EXPECT_GE(ar.value(), v.a_leak);
    EXPECT_LE(ar.value(), v.a_leak + v.a_max);
  }
  // Symmetric valve: a_c(u) = a_r(-u); fully open and closed at the ends of the range.
  EXPECT_DOUBLE_EQ(SupplyArea(v, 0.3), ExhaustArea(v, -0.3));
  EXPECT_NEAR(SupplyArea(v, 5.0), v.a_leak + v.a_max, 1e-4 * v.a_max);
  EXPECT_NEAR(ExhaustArea(v, 5.0), v.a_leak, 1e-12);
}

}  // namespace
}  // namespace pneuma
