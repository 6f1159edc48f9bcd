// CvodesChamberStepper: the stiff reference integrator of the thin-plate
// chamber. Against a very fine RK4, its own sensitivities against central
// differences of itself and against the exact derivatives of the RK4 map,
// the sparse (KLU) multi-chamber path against single chambers, and failure
// reported as false.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "fmt/format.h"
#include "pneuma/models/chamber.h"
#include "pneuma/models/cvodes_chamber.h"

namespace pneuma {
namespace {

template <class T>
T Rk4(const ThinPlateChamber& m, T p, const T& u, const ActuatorInputs& in, double t, int n) {
  const double h = t / n;
  auto f = [&](const T& x) { return m.PressureRate(x, u, in); };
  for (int i = 0; i < n; ++i) {
    const T k1 = f(p), k2 = f(p + 0.5 * h * k1), k3 = f(p + 0.5 * h * k2), k4 = f(p + h * k3);
    p = p + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return p;
}

struct Scenario {
  const char* name;
  double p0, u;
  ActuatorInputs in;
};

// Filling and venting from the reservoirs (through the band), mid-range
// holds, a moving chamber and a drifted compressor.
std::vector<Scenario> Scenarios() {
  ActuatorInputs moving;
  moving.v = 7e-6;
  moving.v_dot = 3e-5;
  ActuatorInputs drifted;
  drifted.p_c = 590e3;
  drifted.v = 4e-6;
  drifted.v_dot = -2e-5;
  return {
      {"fill full open", 101.325e3, 5.0, ActuatorInputs{}},
      {"vent full open", 620e3, -5.0, ActuatorInputs{}},
      {"fill to band", 580e3, 1.0, ActuatorInputs{}},
      {"hold near zero", 350e3, 0.0, ActuatorInputs{}},
      {"small negative", 450e3, -0.1, ActuatorInputs{}},
      {"at room, closed", 101.325e3, -2.0, ActuatorInputs{}},
      {"moving", 300e3, 0.2, moving},
      {"drifted supply", 500e3, 0.4, drifted},
  };
}

constexpr double kDt = 5e-3;  // the 200 Hz control step

TEST(CvodesChamber, TightToleranceAgreesWithFineRk4) {
  const ThinPlateChamber m(ThinPlateParams{});
  CvodesChamberStepper cv(m, 1, 1e-10, 1e-6);
  double worst = 0;
  for (const Scenario& s : Scenarios()) {
    for (double dt : {kDt, 0.05}) {
      double p_next = 0;
      ASSERT_TRUE(cv.Step(&s.p0, &s.u, &s.in, dt, &p_next, nullptr, nullptr)) << s.name;
      EXPECT_GT(cv.last_internal_steps(), 0);
      const double ref = Rk4(m, s.p0, s.u, s.in, dt, 200000);
      const double rel = std::abs(p_next - ref) / ref;
      worst = std::max(worst, rel);
      EXPECT_LT(rel, 1e-8) << s.name << " dt=" << dt << " cvodes=" << p_next << " rk4=" << ref;
    }
  }
  std::printf("CVODES (rtol 1e-10) vs RK4 (2e5 substeps): worst relative difference %.3g\n", worst);
  RecordProperty("worst_relative_error", fmt::format("{:.4g}", worst));
}

TEST(CvodesChamber, DefaultToleranceIsAccurateToAFewPascal) {
  const ThinPlateChamber m(ThinPlateParams{});
  CvodesChamberStepper cv(m, 1);  // rtol 1e-8, atol 1e-2 Pa
  double worst = 0;
  for (const Scenario& s : Scenarios()) {
    double p_next = 0;
    ASSERT_TRUE(cv.Step(&s.p0, &s.u, &s.in, kDt, &p_next, nullptr, nullptr)) << s.name;
    const double err = std::abs(p_next - Rk4(m, s.p0, s.u, s.in, kDt, 100000));
    worst = std::max(worst, err);
    EXPECT_LT(err, 1.0) << s.name;  // [Pa]
  }
  RecordProperty("worst_abs_error_Pa", fmt::format("{:.4g}", worst));
}

TEST(CvodesChamber, RepeatedStepsFollowOneContinuousTrajectory) {
  const ThinPlateChamber m(ThinPlateParams{});
  CvodesChamberStepper cv(m, 1, 1e-10, 1e-6);
  const ActuatorInputs in;
  const double u = 0.05;
  double p = 101.325e3, ref = p;
  for (int k = 0; k < 100; ++k) {
    double next = 0;
    ASSERT_TRUE(cv.Step(&p, &u, &in, kDt, &next, nullptr, nullptr)) << "step " << k;
    p = next;
    ref = Rk4(m, ref, u, in, kDt, 2000);
  }
  EXPECT_NEAR(p, ref, 1e-7 * ref);
}

TEST(CvodesChamber, SensitivitiesMatchCentralDifferencesOfTheStep) {
  const ThinPlateChamber m(ThinPlateParams{});
  CvodesChamberStepper cv(m, 1, 1e-12, 1e-8);
  double worst_p = 0, worst_u = 0;
  for (Scenario s : Scenarios()) {
    // The step map is only C^1 in p0 where the start sits on zero flow of a
    // port (p0 = p_r or p_c): start a little away so central differences see
    // a smooth map.
    if (s.p0 == s.in.p_r) s.p0 = 1.03 * s.in.p_r;
    if (s.p0 == s.in.p_c) s.p0 = 0.99 * s.in.p_c;
    double p_next = 0, dpdp = 0, dpdu = 0;
    ASSERT_TRUE(cv.Step(&s.p0, &s.u, &s.in, kDt, &p_next, &dpdp, &dpdu)) << s.name;
    auto step = [&](double p0, double u) {
      double out = NAN;
      EXPECT_TRUE(cv.Step(&p0, &u, &s.in, kDt, &out, nullptr, nullptr));
      return out;
    };
    // Central differences with one Richardson extrapolation, on steps that
    // move p_next by a few Pa: well above the integrator's own error at these
    // tolerances (~1e-7 Pa), small against the curvature of the map.
    auto richardson = [](auto d, double h) { return (4.0 * d(0.5 * h) - d(h)) / 3.0; };
    const double fd_p = richardson(
        [&](double h) { return (step(s.p0 + h, s.u) - step(s.p0 - h, s.u)) / (2 * h); }, 4.0);  // [Pa]
    const double fd_u = richardson(
        [&](double h) { return (step(s.p0, s.u + h) - step(s.p0, s.u - h)) / (2 * h); },
        std::min(2e-2, 4.0 / std::abs(dpdu)));  // [V]
    const double ep = std::abs(dpdp - fd_p) / std::abs(fd_p);
    const double eu = std::abs(dpdu - fd_u) / std::abs(fd_u);
    std::printf("  %-16s dp/dp0 %.10g (fd %.10g)  dp/du %.10g (fd %.10g) Pa/V\n", s.name, dpdp, fd_p, dpdu, fd_u);
    worst_p = std::max(worst_p, ep);
    worst_u = std::max(worst_u, eu);
    EXPECT_LT(ep, 1e-5) << s.name << " dp/dp0 " << dpdp << " fd " << fd_p;
    EXPECT_LT(eu, 1e-5) << s.name << " dp/du " << dpdu << " fd " << fd_u;
    // Stable dynamics: the step contracts pressure differences.
    EXPECT_GT(dpdp, 0.0);
    EXPECT_LE(dpdp, 1.0 + 1e-9);
  }
  std::printf("CVODES sensitivities vs FD of the step: worst rel. error dp/dp0 %.3g, dp/du %.3g\n", worst_p,
              worst_u);
  RecordProperty("worst_dpdp_error", fmt::format("{:.4g}", worst_p));
  RecordProperty("worst_dpdu_error", fmt::format("{:.4g}", worst_u));
}

TEST(CvodesChamber, SensitivitiesMatchExactDerivativesOfFineRk4) {
  const ThinPlateChamber m(ThinPlateParams{});
  CvodesChamberStepper cv(m, 1, 1e-10, 1e-6);
  for (const Scenario& s : Scenarios()) {
    double p_next = 0, dpdp = 0, dpdu = 0;
    ASSERT_TRUE(cv.Step(&s.p0, &s.u, &s.in, kDt, &p_next, &dpdp, &dpdu)) << s.name;
    const Dual<2> ref = Rk4(m, SeedDual<2>(s.p0, 0), SeedDual<2>(s.u, 1), s.in, kDt, 20000);
    EXPECT_NEAR(p_next, ref.value(), 1e-8 * ref.value()) << s.name;
    EXPECT_NEAR(dpdp, ref.derivatives()(0), 1e-6 * std::abs(ref.derivatives()(0))) << s.name;
    EXPECT_NEAR(dpdu, ref.derivatives()(1), 1e-6 * std::abs(ref.derivatives()(1)) + 1e-3) << s.name;
  }
}

TEST(CvodesChamber, SensitivitiesAreOptionalAndDoNotChangeTheState) {
  const ThinPlateChamber m(ThinPlateParams{});
  CvodesChamberStepper cv(m, 1, 1e-10, 1e-6);
  const Scenario s = Scenarios()[3];
  double with = 0, without = 0, dpdp = 0;
  ASSERT_TRUE(cv.Step(&s.p0, &s.u, &s.in, kDt, &with, &dpdp, nullptr));   // only one derivative requested
  ASSERT_TRUE(cv.Step(&s.p0, &s.u, &s.in, kDt, &without, nullptr, nullptr));
  EXPECT_NEAR(with, without, 1e-8 * with);
  EXPECT_GT(dpdp, 0.0);
  double dpdu = 0;
  ASSERT_TRUE(cv.Step(&s.p0, &s.u, &s.in, kDt, &with, nullptr, &dpdu));
  EXPECT_GT(dpdu, 0.0);  // more command, more pressure
}

TEST(CvodesChamber, SparseMultiChamberMatchesSingleChambers) {
  ThinPlateParams params;
  params.a_seal = 1e-8;
  const ThinPlateChamber m(params);
  const std::vector<Scenario> all = Scenarios();
  const Scenario sc[3] = {all[0], all[6], all[7]};  // different commands and inputs
  double p[3], u[3], next[3], dpdp[3], dpdu[3];
  ActuatorInputs in[3];
  for (int i = 0; i < 3; ++i) {
    p[i] = sc[i].p0;
    u[i] = sc[i].u;
    in[i] = sc[i].in;
  }
  CvodesChamberStepper multi(m, 3, 1e-10, 1e-6);
  EXPECT_EQ(multi.n_act(), 3);
  CvodesChamberStepper single(m, 1, 1e-10, 1e-6);
  EXPECT_EQ(single.n_act(), 1);
  for (double dt : {kDt, 0.02}) {
    ASSERT_TRUE(multi.Step(p, u, in, dt, next, dpdp, dpdu));
    for (int i = 0; i < 3; ++i) {
      double n1 = 0, s1 = 0, s2 = 0;
      ASSERT_TRUE(single.Step(&p[i], &u[i], &in[i], dt, &n1, &s1, &s2));
      EXPECT_NEAR(next[i], n1, 1e-8 * n1) << sc[i].name;
      EXPECT_NEAR(dpdp[i], s1, 1e-6 * std::abs(s1)) << sc[i].name;
      EXPECT_NEAR(dpdu[i], s2, 1e-6 * std::abs(s2) + 1e-3) << sc[i].name;
    }
  }
  // Permuting the chambers permutes the answers (no coupling between them).
  double pp[3] = {p[2], p[0], p[1]}, uu[3] = {u[2], u[0], u[1]}, nn[3];
  ActuatorInputs ii[3] = {in[2], in[0], in[1]};
  ASSERT_TRUE(multi.Step(p, u, in, kDt, next, nullptr, nullptr));
  ASSERT_TRUE(multi.Step(pp, uu, ii, kDt, nn, nullptr, nullptr));
  EXPECT_NEAR(nn[0], next[2], 1e-8 * next[2]);
  EXPECT_NEAR(nn[1], next[0], 1e-8 * next[0]);
  EXPECT_NEAR(nn[2], next[1], 1e-8 * next[1]);
}

TEST(CvodesChamber, ManyChambersThroughKlu) {
  const ThinPlateChamber m(ThinPlateParams{});
  constexpr int n = 40;  // the hand
  std::vector<double> p(n), u(n), next(n), dpdp(n), dpdu(n);
  std::vector<ActuatorInputs> in(n);
  for (int i = 0; i < n; ++i) {
    p[i] = 101.325e3 + i * 12e3;
    u[i] = -0.5 + i * 0.025;
    in[i].v = 4e-6 + i * 1e-7;
  }
  CvodesChamberStepper cv(m, n, 1e-10, 1e-6);
  ASSERT_TRUE(cv.Step(p.data(), u.data(), in.data(), kDt, next.data(), dpdp.data(), dpdu.data()));
  for (int i = 0; i < n; i += 7) {
    const Dual<2> ref = Rk4(m, SeedDual<2>(p[i], 0), SeedDual<2>(u[i], 1), in[i], kDt, 20000);
    EXPECT_NEAR(next[i], ref.value(), 1e-8 * ref.value()) << i;
    EXPECT_NEAR(dpdp[i], ref.derivatives()(0), 1e-6 * std::abs(ref.derivatives()(0))) << i;
    EXPECT_NEAR(dpdu[i], ref.derivatives()(1), 1e-6 * std::abs(ref.derivatives()(1)) + 1e-3) << i;
  }
}

TEST(CvodesChamber, ReturnsFalseOnGarbageAndRecovers) {
  const ThinPlateChamber m(ThinPlateParams{});
  for (int n : {1, 3}) {
    CvodesChamberStepper cv(m, n);
    std::vector<double> p(n, 300e3), u(n, 0.0), next(n), dpdp(n), dpdu(n);
    std::vector<ActuatorInputs> in(n);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    auto step = [&](double dt) { return cv.Step(p.data(), u.data(), in.data(), dt, next.data(), dpdp.data(), dpdu.data()); };

    p[n - 1] = nan;
    EXPECT_FALSE(step(kDt)) << "NaN pressure, n=" << n;
    p[n - 1] = 300e3;
    u[0] = inf;
    EXPECT_FALSE(step(kDt)) << "infinite command, n=" << n;
    u[0] = 0.0;
    in[0].v = 0.0;
    EXPECT_FALSE(step(kDt)) << "zero volume, n=" << n;
    in[0].v = 5e-6;
    in[0].p_c = nan;
    EXPECT_FALSE(step(kDt)) << "NaN supply, n=" << n;
    in[0].p_c = 620e3;
    EXPECT_FALSE(step(0.0)) << "zero dt";
    EXPECT_FALSE(step(-kDt)) << "negative dt";
    EXPECT_FALSE(step(nan)) << "NaN dt";
    // Finite but absurd inputs make the rate overflow inside CVODES: the
    // right-hand side reports the error and the step ends in false.
    in[0].v = 1e-310;
    EXPECT_FALSE(step(kDt)) << "denormal volume, n=" << n;
    in[0].v = 5e-6;
    p[0] = 1e308;
    EXPECT_FALSE(step(kDt)) << "overflowing pressure, n=" << n;
    p[0] = 300e3;
    // The stepper is still usable afterwards.
    ASSERT_TRUE(step(kDt)) << "n=" << n;
    for (int i = 0; i < n; ++i) EXPECT_NEAR(next[i], Rk4(m, 300e3, 0.0, in[i], kDt, 10000), 1.0);
  }
}

TEST(CvodesChamber, ConstructorRejectsBadArguments) {
  const ThinPlateChamber m(ThinPlateParams{});
  EXPECT_THROW(CvodesChamberStepper(m, 0), std::invalid_argument);
  EXPECT_THROW(CvodesChamberStepper(m, 1, -1.0, 1e-2), std::invalid_argument);
  EXPECT_THROW(CvodesChamberStepper(m, 1, 1e-8, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace pneuma
