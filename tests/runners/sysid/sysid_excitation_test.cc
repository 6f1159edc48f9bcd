// The three identification plans and the classification of a log by its command.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <set>

#include "pneuma/runners/sysid/excitation.h"

namespace pneuma::sysid {
namespace {

constexpr double kRate = 200.0;
constexpr double kPi = 3.14159265358979323846;

SysidLog LogOf(const std::vector<double>& u) {
  SysidLog log;
  for (std::size_t k = 0; k < u.size(); ++k) log.Append(static_cast<double>(k) / kRate, u[k], 2e5, 5e-6, 0, 6.2e5, 1.01e5);
  return log;
}

TEST(SysidExcitation, StepsReachEveryLevelFromBothExtremesAndHold) {
  ExcitationSettings s;
  s.kind = ExcitationKind::kSteps;
  const std::vector<double> u = MakeExcitation(s, kRate);
  const auto hold = static_cast<std::size_t>(s.steps.hold_s * kRate), reset = static_cast<std::size_t>(s.steps.reset_s * kRate);
  ASSERT_EQ(u.size(), s.steps.levels.size() * 2 * (hold + reset));
  std::multiset<double> from_vent, from_fill;
  for (std::size_t k = 1; k < u.size(); ++k) {
    if (u[k] == u[k - 1]) continue;
    if (u[k - 1] == s.u_min && u[k] != s.u_max) from_vent.insert(u[k]);
    if (u[k - 1] == s.u_max) from_fill.insert(u[k]);
    // Every level is held for hold_s.
    if (u[k - 1] == s.u_min || u[k - 1] == s.u_max) {
      if (u[k] == s.u_min || u[k] == s.u_max) continue;
      for (std::size_t j = 0; j < hold; ++j) ASSERT_EQ(u[k + j], u[k]) << "hold broken at " << k + j;
    }
  }
  for (double level : s.steps.levels) {
    EXPECT_EQ(from_vent.count(level), 1u) << level;
    EXPECT_EQ(from_fill.count(level), 1u) << level;
  }
  EXPECT_EQ(u.front(), s.u_min);  // starts with a full vent
}

TEST(SysidExcitation, StepsOrderIsSeeded) {
  ExcitationSettings s;
  s.kind = ExcitationKind::kSteps;
  s.seed = 4;
  const auto a = MakeExcitation(s, kRate), b = MakeExcitation(s, kRate);
  EXPECT_EQ(a, b);
  s.seed = 5;
  EXPECT_NE(a, MakeExcitation(s, kRate));
  s.steps.shuffle = false;
  const auto c = MakeExcitation(s, kRate);
  EXPECT_EQ(c[static_cast<std::size_t>(s.steps.reset_s * kRate)], s.steps.levels.front());
}

TEST(SysidExcitation, SweepCoversTheRangeUpAndDownSlowlyNearZero) {
  ExcitationSettings s;
  s.kind = ExcitationKind::kSweep;
  const std::vector<double> u = MakeExcitation(s, kRate);
  EXPECT_EQ(u.front(), s.u_min);
  EXPECT_EQ(u.back(), s.u_min);
  EXPECT_EQ(*std::max_element(u.begin(), u.end()), s.u_max);
  double max_step = 0, max_center_step = 0, center_time = 0;
  for (std::size_t k = 1; k < u.size(); ++k) {
    const double d = std::abs(u[k] - u[k - 1]);
    max_step = std::max(max_step, d);
    if (std::abs(u[k]) < s.sweep.center_halfwidth) {
      max_center_step = std::max(max_center_step, d);
      center_time += 1.0 / kRate;
    }
  }
  EXPECT_LE(max_step, s.sweep.rate_edge / kRate * (1 + 1e-9));
  EXPECT_LE(max_center_step, s.sweep.rate_center / kRate * 1.01);  // the step entering the centre is a bit faster
  // Both crossings of the centre take 2 * 2 * halfwidth / rate_center.
  EXPECT_NEAR(center_time, 4 * s.sweep.center_halfwidth / s.sweep.rate_center, 0.1);
}

TEST(SysidExcitation, RandomIsSeededBoundedAndLowPassed) {
  ExcitationSettings s;
  s.kind = ExcitationKind::kRandom;
  s.random.duration_s = 30;
  const std::vector<double> u = MakeExcitation(s, kRate);
  ASSERT_EQ(u.size(), 6000u);
  EXPECT_EQ(u, MakeExcitation(s, kRate));
  for (double x : u) {
    EXPECT_GE(x, -s.random.wide_amplitude - 0.3);  // filter overshoot only
    EXPECT_LE(x, s.random.wide_amplitude + 0.3);
  }
  // Spectrum: the band above 70 Hz holds a tiny share of the power below the 30 Hz cutoff.
  const std::size_t n = 4096;
  double low = 0, high = 0;
  for (std::size_t bin = 1; bin < n / 2; ++bin) {
    const double f = static_cast<double>(bin) * kRate / static_cast<double>(n);
    if (f > 30 && f < 70) continue;
    std::complex<double> acc(0, 0);
    for (std::size_t k = 0; k < n; ++k)
      acc += u[k] * std::exp(std::complex<double>(0, -2 * kPi * static_cast<double>(bin * k) / static_cast<double>(n)));
    (f <= 30 ? low : high) += std::norm(acc);
  }
  EXPECT_LT(high / low, 1e-3) << "high/low power " << high / low;
  s.seed = 2;
  EXPECT_NE(u, MakeExcitation(s, kRate));
}

TEST(SysidExcitation, ClassifiesEachPlan) {
  for (auto kind : {ExcitationKind::kSteps, ExcitationKind::kSweep, ExcitationKind::kRandom}) {
    ExcitationSettings s;
    s.kind = kind;
    s.random.duration_s = 20;
    EXPECT_EQ(ClassifyLog(LogOf(MakeExcitation(s, kRate))), kind) << ExcitationKindName(kind);
  }
}

TEST(SysidExcitation, BadSettingsAreExplained) {
  ExcitationSettings s;
  s.u_min = 1;
  s.u_max = -1;
  EXPECT_NE(s.Explain().find("u_min < u_max"), std::string::npos);
  s = {};
  s.steps.levels = {0.0, 7.0};
  EXPECT_NE(s.Explain().find("level 7"), std::string::npos);
  EXPECT_THROW(MakeExcitation(s, kRate), std::invalid_argument);
  s = {};
  EXPECT_THROW(MakeExcitation(s, 0.0), std::invalid_argument);
  EXPECT_THROW(ParseExcitationKind("chirp"), std::invalid_argument);
  EXPECT_EQ(ParseExcitationKind("sweep"), ExcitationKind::kSweep);
}

}  // namespace
}  // namespace pneuma::sysid
