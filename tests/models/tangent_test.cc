// Tangent (models/tangent.h) against Eigen's AutoDiff on the same templates:
// every operator and function, and the parametric step it serves.
#include <gtest/gtest.h>

#include <cmath>

#include "pneuma/models/autodiff.h"
#include "pneuma/models/parametric.h"
#include "pneuma/models/tangent.h"

namespace pneuma {
namespace {

// Uses every operation Tangent defines, mixed with doubles on both sides.
template <class T>
T Everything(const T& x) {
  using std::exp;
  using std::log;
  using std::sqrt;
  T y = 2.0 * x + x * x - 1.5 / (x + 3.0) + exp(-0.3 * x) * sqrt(x * x + 1.0) - log(x + 4.0) / 7.0;
  y += x;
  y -= 0.25 * x;
  y *= (1.0 + x);
  y /= (2.0 - x * 0.1);
  return -y + (x - 0.5) * (3.0 - x) / x;
}

TEST(Tangent, AgreesWithAutoDiffOnEveryOperation) {
  for (double x = -0.9; x <= 2.5; x += 0.137) {
    if (std::abs(x) < 1e-3) continue;
    const Tangent t = Everything(SeedTangent(x));
    const Dual<1> a = Everything(SeedDual<1>(x, 0));
    EXPECT_NEAR(t.v, a.value(), 1e-14 * std::max(1.0, std::abs(a.value()))) << x;
    EXPECT_NEAR(t.d, a.derivatives()(0), 1e-13 * std::max(1.0, std::abs(a.derivatives()(0)))) << x;
    EXPECT_EQ(t.v, Everything(x)) << "the value is the double code's";
  }
}

TEST(Tangent, ParametricStepPartsAgreeWithAutoDiffAndFiniteDifferences) {
  const ParametricParams c;
  ActuatorInputs in;
  in.v = 5e-6;
  in.v_dot = 2e-6;
  const double pc = 0.6, pr = 0.1;
  for (const double dt : {1e-7, 1e-3, 5e-3, 0.05}) {  // the series branch (small x) and the quotient
    for (double u = -5; u <= 5; u += 0.173) {
      const auto t = ParametricExactStepParts(c, SeedTangent(u), in, pc, pr, dt);
      const auto a = ParametricExactStepParts(c, SeedDual<1>(u, 0), in, pc, pr, dt);
      EXPECT_NEAR(t.decay.d, a.decay.derivatives()(0), 1e-12 * std::max(1.0, std::abs(t.decay.d))) << u;
      EXPECT_NEAR(t.forced.d, a.forced.derivatives()(0), 1e-12 * std::max(1.0, std::abs(t.forced.d))) << u;
      const auto v = ParametricExactStepParts(c, u, in, pc, pr, dt);
      EXPECT_EQ(t.decay.v, v.decay);
      EXPECT_EQ(t.forced.v, v.forced);
      // Central differences of p_next = decay p + forced at p = 0.3 MPa.
      const double h = 1e-6, p = 0.3;
      auto step = [&](double uu) { return ParametricExactStep(c, p, uu, in, pc, pr, dt); };
      const double fd = (step(u + h) - step(u - h)) / (2 * h);
      EXPECT_NEAR(p * t.decay.d + t.forced.d, fd, 1e-6 * std::max(1.0, std::abs(fd))) << "u " << u << " dt " << dt;
    }
  }
}

}  // namespace
}  // namespace pneuma
