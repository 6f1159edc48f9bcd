// The one RK4 step: fourth order, the classical stability function, and the
// limit the project's checks use is the edge of its real-axis stability.
#include "pneuma/models/rk4.h"

#include <gtest/gtest.h>

#include <cmath>

#include "pneuma/models/autodiff.h"

namespace pneuma {
namespace {

double Amplification(double z) { return 1 + z + z * z / 2 + z * z * z / 6 + z * z * z * z / 24; }

TEST(Rk4, OneStepOfTheLinearDecayIsTheStabilityPolynomial) {
  for (double hl : {0.1, 1.0, 2.0, 2.7, 3.0}) {
    const double lambda = 1000.0, h = hl / lambda;
    const double x = Rk4Substeps([&](double p) { return -lambda * p; }, 1.0, h, 1);
    EXPECT_NEAR(x, Amplification(-hl), 1e-14) << hl;
  }
  // kRk4RealStabilityLimit is where |R(-z)| reaches 1.
  EXPECT_LT(std::abs(Amplification(-kRk4RealStabilityLimit)), 1.0);
  EXPECT_GT(std::abs(Amplification(-kRk4RealStabilityLimit - 0.001)), 1.0);
}

TEST(Rk4, TimedStepIntegratesACubicInTimeExactly) {
  // x' = t^3 from 0: RK4 is exact for polynomials of degree <= 3 in t.
  double x = 0, k1, k2, k3, k4, xt;
  const double t0 = 0.7, h = 0.3;
  const auto rate = [&](double since, const double*, double* d) {
    const double t = t0 + since;
    *d = t * t * t;
    return true;
  };
  ASSERT_TRUE(Rk4StepTimed(rate, 1, &x, h, Rk4Scratch<double>{&k1, &k2, &k3, &k4, &xt}));
  EXPECT_NEAR(x, (std::pow(t0 + h, 4) - std::pow(t0, 4)) / 4, 1e-15);
}

TEST(Rk4, AFailedRateLeavesTheStateAlone) {
  double x[2] = {1.0, 2.0}, k1[2], k2[2], k3[2], k4[2], xt[2];
  int calls = 0;
  const auto rate = [&](double, const double* a, double* d) {
    d[0] = a[1];
    d[1] = -a[0];
    return ++calls < 3;
  };
  EXPECT_FALSE(Rk4StepTimed(rate, 2, x, 0.1, Rk4Scratch<double>{k1, k2, k3, k4, xt}));
  EXPECT_EQ(x[0], 1.0);
  EXPECT_EQ(x[1], 2.0);
}

TEST(Rk4, ValuesAreTheSameUnderAutoDiff) {
  const auto f = [](const auto& p) { return -3.0 * p * p; };
  const double v = Rk4Substeps(f, 0.8, 0.01, 7);
  const Dual<1> d = Rk4Substeps(f, SeedDual<1>(0.8, 0), 0.01, 7);
  EXPECT_EQ(d.value(), v);
  EXPECT_GT(d.derivatives()(0), 0.0);
}

}  // namespace
}  // namespace pneuma
