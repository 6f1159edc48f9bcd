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
  for (const char* kind : {"step", "sine", "jump"}) {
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
