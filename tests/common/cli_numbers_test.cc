// The CLI's checks for seconds and hertz (common/cli_numbers.h): NaN,
// negative and overflowing values are refused with the option's name
// (issue 16: `mpc --duration -5` and `nan` ran as "no limit",
// `rig --hello-timeout 9.3e9` overflowed).
#include "pneuma/common/cli_numbers.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace pneuma::cli {
namespace {

std::string Parse(const CLI::Validator& check, const std::string& value) {
  CLI::App app;
  double v = -1;
  app.add_option("--x", v)->check(check);
  std::vector<std::string> args = {"--x", value};
  std::reverse(args.begin(), args.end());  // CLI11 parses a reversed vector
  try {
    app.parse(args);
  } catch (const CLI::ParseError& e) {
    return e.what();
  }
  return "ok " + std::to_string(v);
}

TEST(CliNumbers, SecondsAreFiniteInRangeAndSigned) {
  EXPECT_EQ(Parse(NonNegativeSeconds(), "0"), "ok 0.000000");
  EXPECT_EQ(Parse(NonNegativeSeconds(), "2.5"), "ok 2.500000");
  EXPECT_NE(Parse(NonNegativeSeconds(), "-5").find("--x: expected a finite number >= 0 s and at most 1000000 s, got -5"),
            std::string::npos)
      << Parse(NonNegativeSeconds(), "-5");
  EXPECT_NE(Parse(NonNegativeSeconds(), "nan").find("got nan"), std::string::npos);
  EXPECT_NE(Parse(NonNegativeSeconds(), "inf").find("got inf"), std::string::npos);
  EXPECT_NE(Parse(PositiveSeconds(), "0").find("expected a finite number > 0 s"), std::string::npos);
  EXPECT_NE(Parse(PositiveSeconds(), "9.3e9").find("got 9.3e9"), std::string::npos);
  EXPECT_EQ(Parse(PositiveSeconds(), "1e6"), "ok 1000000.000000");
  EXPECT_NE(Parse(PositiveSeconds(), "fast").find("got fast"), std::string::npos);
}

TEST(CliNumbers, RatesAreFinitePositiveAndCapped) {
  EXPECT_EQ(Parse(PositiveHz(), "200"), "ok 200.000000");
  EXPECT_NE(Parse(PositiveHz(), "0").find("expected a finite number > 0 Hz and at most 100000 Hz"), std::string::npos);
  EXPECT_NE(Parse(PositiveHz(), "nan").find("got nan"), std::string::npos);
  EXPECT_NE(Parse(PositiveHz(), "2e5").find("got 2e5"), std::string::npos);
  EXPECT_NE(Parse(HzIn(1e-3, 1e5), "1e-4").find(">= 0.001 Hz"), std::string::npos);
}

}  // namespace
}  // namespace pneuma::cli
