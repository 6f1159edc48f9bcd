// `pneuma command`'s sources (docs/reference-channel.md): the strict CSV
// reader names file and line, interpolates and holds; the generators.
#include "pneuma/runners/loops/commander.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace pneuma {
namespace {

std::string ErrorOf(const std::string& text) {
  try {
    ParseTargetCsv(text, "t.csv");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(TargetCsv, InterpolatesAndHolds) {
  const auto s = ParseTargetCsv("t, ch0, ch1\n0, 2e5, 3e5\n1.0, 4e5, 3e5\n\n2, 4e5, 1e5\n", "t.csv");
  ASSERT_EQ(s->channels(), 2);
  double v[2];
  s->At(-1, 0, v);
  EXPECT_DOUBLE_EQ(v[0], 2e5);
  s->At(0.25, 0, v);
  EXPECT_DOUBLE_EQ(v[0], 2.5e5);
  s->At(1.5, 0, v);
  EXPECT_DOUBLE_EQ(v[1], 2e5);
  s->At(10, 0, v);
  EXPECT_DOUBLE_EQ(v[0], 4e5);
  EXPECT_DOUBLE_EQ(v[1], 1e5);
  EXPECT_EQ(ParseTargetCsv("0,1\n", "t.csv")->channels(), 1);  // no header
}

TEST(TargetCsv, StrictErrorsNameFileAndLine) {
  EXPECT_EQ(ErrorOf("t,a,b\n0,1,2\n1,1\n"), "t.csv:3: expected 3 columns (t + 2 channels), got 2");
  EXPECT_EQ(ErrorOf("t,a\n0,1\n1,x\n"), "t.csv:3: column 2: expected a finite number, got 'x'");
  EXPECT_EQ(ErrorOf("t,a\n0,1\n1,nan\n"), "t.csv:3: column 2: expected a finite number, got 'nan'");
  EXPECT_EQ(ErrorOf("t,a\n0,1\n0,2\n"), "t.csv:3: t 0 s: expected strictly after the previous row's 0 s");
  EXPECT_EQ(ErrorOf("t,a\n-1,1\n"), "t.csv:2: t -1 s: expected >= 0");
  EXPECT_EQ(ErrorOf("t,a\n"), "t.csv: no rows (expected t, ch0, ch1, ...)");
  EXPECT_EQ(ErrorOf("t\n0\n"), "t.csv:2: expected t and at least one channel");
  EXPECT_EQ(ErrorOf("t,a\n0,1e5 junk\n"), "t.csv:2: column 2: expected a finite number, got '1e5 junk'");
}

TEST(Generators, StayInRangeAndJumpChangesTheWholeFuture) {
  GeneratorSpec g;
  g.low = 2e5;
  g.high = 5e5;
  g.period = 0.5;
  for (const char* kind : {"step", "sine", "jump", "gesture"}) {
    g.kind = kind;
    const auto s = MakeGenerator(g, 2, false);
    for (double t = 0; t < 5; t += 0.013) {
      double v[2];
      s->At(t, t, v);
      EXPECT_GE(v[0], g.low - 1e-6) << kind;
      EXPECT_LE(v[0], g.high + 1e-6) << kind;
    }
  }
  // jump: the value planned for t = 3 s depends on when it is asked.
  g.kind = "jump";
  const auto j = MakeGenerator(g, 1, false);
  int differ = 0;
  for (double now = 0; now < 3; now += 0.25) {
    double a, b;
    j->At(3.0, now, &a);
    j->At(3.0, now + 0.25, &b);
    differ += a != b;
  }
  EXPECT_GT(differ, 0);
  g.kind = "wave";
  EXPECT_THROW(MakeGenerator(g, 1, false), std::invalid_argument);
  g.kind = "step";
  g.high = 3e6;
  EXPECT_THROW(MakeGenerator(g, 1, false), std::invalid_argument);
}

// gesture: every channel's future changes at the same instants (one
// regime for the whole hand), smooth in between, channels out of phase.
TEST(Generators, GestureChangesEveryChannelsFutureAtOnce) {
  GeneratorSpec g;
  g.kind = "gesture";
  g.low = -0.1;
  g.high = 0.1;
  g.period = 0.5;
  const int joints = 4;
  const auto s = MakeGenerator(g, 2 * joints, true);
  int instants = 0;
  for (double now = 0; now < 5; now += 0.01) {
    double a[2 * joints], b[2 * joints];
    s->At(now + 0.2, now, a);
    s->At(now + 0.2, now + 0.01, b);
    int changed = 0;
    for (int j = 0; j < joints; ++j) changed += a[2 * j] != b[2 * j];
    EXPECT_TRUE(changed == 0 || changed == joints) << "at " << now << ": " << changed << " of " << joints;
    instants += changed == joints;
  }
  EXPECT_GT(instants, 3);  // about 10 expected (mean gap 0.5 s over 5 s)
  double v[2 * joints];
  s->At(1.0, 1.0, v);
  EXPECT_NE(v[0], v[2]);  // joints are not in lockstep
  EXPECT_EQ(v[1], g.p_cc);
  // Within one regime the motion is smooth: a 1 ms step moves it by at most
  // amplitude x 2 pi / period x 1 ms.
  double x0[2 * joints], x1[2 * joints];
  s->At(2.000, 2.0, x0);
  s->At(2.001, 2.0, x1);
  for (int j = 0; j < joints; ++j) EXPECT_LE(std::abs(x1[2 * j] - x0[2 * j]), 0.05 * 2 * 3.1416 / 0.5 * 1e-3 + 1e-12);
}

TEST(Generators, TorqueModeFillsEachJointsCoContraction) {
  GeneratorSpec g;
  g.kind = "sine";
  g.low = -1;
  g.high = 1;
  g.p_cc = 3e5;
  const auto s = MakeGenerator(g, 4, true);
  double v[4];
  s->At(0.25, 0.25, v);
  EXPECT_NEAR(v[0], 1.0, 1e-12);
  EXPECT_EQ(v[1], 3e5);
  EXPECT_EQ(v[3], 3e5);
}

}  // namespace
}  // namespace pneuma
