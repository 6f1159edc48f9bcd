// Parameter validation: every Explain() accepts the defaults and rejects each
// bad value with a message naming the field; constructors refuse bad sets.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "pneuma/models/chamber.h"
#include "pneuma/models/joint.h"
#include "pneuma/models/parametric.h"

namespace pneuma {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

template <class P>
struct BadValue {
  std::string field;  // text the message must contain
  std::function<void(P&)> spoil;
};

template <class P>
void ExpectAllRejected(const std::vector<BadValue<P>>& cases, const std::function<std::string(const P&)>& explain) {
  EXPECT_EQ(explain(P{}), "") << "defaults must be valid";
  for (const BadValue<P>& c : cases) {
    P p;
    c.spoil(p);
    const std::string why = explain(p);
    EXPECT_FALSE(why.empty()) << "not rejected: " << c.field;
    EXPECT_NE(why.find(c.field), std::string::npos) << "message '" << why << "' does not name " << c.field;
  }
}

TEST(ParamsValidation, GasConstants) {
  ExpectAllRejected<GasConstants>(
      {
          {"gas.kappa", [](GasConstants& g) { g.kappa = 1.0; }},
          {"gas.kappa", [](GasConstants& g) { g.kappa = kNan; }},
          {"gas.R", [](GasConstants& g) { g.R = -8.314; }},
          {"gas.M", [](GasConstants& g) { g.M = 0.0; }},
          {"gas.T", [](GasConstants& g) { g.T = kNan; }},
          {"gas.T", [](GasConstants& g) { g.T = -1.0; }},
          {"gas.C", [](GasConstants& g) { g.C = 1.5; }},
          {"gas.C", [](GasConstants& g) { g.C = 0.0; }},
          {"gas.Z", [](GasConstants& g) { g.Z = kInf; }},
      },
      [](const GasConstants& g) { return g.Explain(); });
}

TEST(ParamsValidation, ValveParams) {
  ExpectAllRejected<ValveParams>(
      {
          {"valve.a_max", [](ValveParams& v) { v.a_max = 0.0; }},
          {"valve.a_leak", [](ValveParams& v) { v.a_leak = -1e-10; }},
          {"valve.b", [](ValveParams& v) { v.b = 0.0; }},
          {"valve.k", [](ValveParams& v) { v.k = kNan; }},
          {"valve.u0", [](ValveParams& v) { v.u0 = kInf; }},
      },
      [](const ValveParams& v) { return v.Explain(); });
}

TEST(ParamsValidation, ThinPlateParams) {
  ExpectAllRejected<ThinPlateParams>(
      {
          {"a_seal", [](ThinPlateParams& p) { p.a_seal = -1e-8; }},
          {"a_seal", [](ThinPlateParams& p) { p.a_seal = kNan; }},
          {"delta", [](ThinPlateParams& p) { p.delta = 0.0; }},
          {"delta", [](ThinPlateParams& p) { p.delta = 0.5; }},
          // Nested parameter sets report their own field.
          {"gas.C", [](ThinPlateParams& p) { p.gas.C = 2.0; }},
          {"valve.k", [](ThinPlateParams& p) { p.valve.k = -2.5; }},
      },
      [](const ThinPlateParams& p) { return p.Explain(); });
  ThinPlateParams bad;
  bad.valve.a_max = -1;
  EXPECT_THROW(ThinPlateChamber{bad}, std::invalid_argument);
  EXPECT_NO_THROW(ThinPlateChamber{ThinPlateParams{}});
}

TEST(ParamsValidation, ThinPlateBandMustFitTheSubsonicBranch) {
  // Explain and the flow constants share the bound delta < 1 - 1/theta
  // (~0.472 for air): every delta Explain accepts must also build a chamber.
  for (double delta : {1e-4, 0.005, 0.1, 0.39, 0.47}) {
    ThinPlateParams p;
    p.delta = delta;
    ASSERT_EQ(p.Explain(), "");
    EXPECT_NO_THROW(ThinPlateChamber{p}) << delta;
  }
}

TEST(ParamsValidation, ParametricParams) {
  ExpectAllRejected<ParametricParams>(
      {
          {"finite", [](ParametricParams& c) { c.c4 = kNan; }},
          {"params.cg", [](ParametricParams& c) { c.cg = 0.0; }},
          {"params.c6", [](ParametricParams& c) { c.c6 = -0.1; }},
          {"params.c3", [](ParametricParams& c) { c.c3 = -1.0; }},
          {"params.c4", [](ParametricParams& c) { c.c4 = -1.0; }},
          // Negative slope magnitude: r(u) < 0 at the ends of the range.
          {"r(u)", [](ParametricParams& c) { c.c7 = -55.0; }},
          // Positive at both ends but negative around its interior minimum
          // (near ut = -c8 cg / sqrt(1 - c8^2)): only the interior check sees it.
          {"r(u)", [](ParametricParams& c) { c.c9 = -0.1; }},
          // Strong asymmetry |c8| > 1: r(u) is monotone and negative at one end.
          {"r(u)", [](ParametricParams& c) { c.c8 = 1.5; }},
      },
      [](const ParametricParams& c) { return c.Explain(); });
}

// Explain's verdict on the rate agrees with a dense scan of r(u) over the range.
TEST(ParamsValidation, ParametricRateCheckAgreesWithDenseScan) {
  int rejected = 0, accepted = 0;
  for (double c8 : {-1.2, -0.6, 0.0, 0.19238, 0.9, 1.1}) {
    for (double c9 : {-2.0, -0.5, -0.05, 0.02, 0.5, 3.2193}) {
      for (double range : {0.5, 5.0}) {
        ParametricParams c;
        c.c8 = c8;
        c.c9 = c9;
        double min_r = INFINITY;
        for (int i = 0; i <= 200000; ++i) min_r = std::min(min_r, RelaxationRate(c, -range + 2 * range * i / 200000.0));
        if (std::abs(min_r) < 1e-3) continue;  // too close to call on a grid
        const std::string why = c.Explain(-range, range);
        if (min_r > 0) {
          EXPECT_EQ(why, "") << "c8=" << c8 << " c9=" << c9 << " range " << range << " min r " << min_r;
          ++accepted;
        } else {
          EXPECT_NE(why.find("r(u)"), std::string::npos)
              << "c8=" << c8 << " c9=" << c9 << " range " << range << " min r " << min_r;
          ++rejected;
        }
      }
    }
  }
  EXPECT_GT(accepted, 5);
  EXPECT_GT(rejected, 5);
}

TEST(ParamsValidation, JointParams) {
  ExpectAllRejected<JointParams>(
      {
          {"joint.area", [](JointParams& j) { j.area = 0.0; }},
          {"joint.r_p", [](JointParams& j) { j.r_p = -0.01; }},
          {"joint.l_mid", [](JointParams& j) { j.l_mid = kNan; }},
          {"joint.v_dead", [](JointParams& j) { j.v_dead = 0.0; }},
          {"joint.inertia", [](JointParams& j) { j.inertia = -5e-4; }},
          {"joint.b_j", [](JointParams& j) { j.b_j = -0.01; }},
          {"joint.k_j", [](JointParams& j) { j.k_j = kNan; }},
          {"joint.th_max", [](JointParams& j) { j.th_max = 0.0; }},
          // r_p * th_max >= l_mid would close a chamber at the joint limit.
          {"joint.th_max", [](JointParams& j) { j.th_max = 2.0; }},
      },
      [](const JointParams& j) { return j.Explain(); });
}

}  // namespace
}  // namespace pneuma
