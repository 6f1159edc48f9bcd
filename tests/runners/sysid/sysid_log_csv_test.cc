// Identification logs: the reader accepts what the format allows and rejects
// every bad log with a message naming the file, the line and the column.
#include <gtest/gtest.h>

#include <string>

#include "pneuma/runners/sysid/log_csv.h"
#include "pneuma/runners/sysid/sysid_run.h"
#include "pneuma/runners/sysid/validation.h"
#include "tests/runners/sysid/sysid_test_support.h"

namespace pneuma::sysid {
namespace {

/// A valid log text: header + n rows at 200 Hz.
std::string LogText(int n, const std::string& header = "t,u,p,v,v_dot,p_c,p_r") {
  std::string s = header + "\n";
  for (int k = 0; k < n; ++k)
    s += std::to_string(k * 0.005) + ",0.1," + std::to_string(200e3 + k) + ",5e-06,0,620000,101325\n";
  return s;
}

/// The message of the LogError that parsing `text` throws ("" when none).
std::string ErrorOf(const std::string& text, const std::string& origin = "bad.csv") {
  try {
    ParseLogCsv(text, origin);
  } catch (const LogError& e) {
    return e.what();
  }
  return "";
}

TEST(SysidLogCsv, RoundTripIsExact) {
  SysidLog log;
  log.source = "x";
  for (int k = 0; k < 30; ++k)
    log.Append(k * 0.005 + 1e-13, 0.1 * k - 1.0 / 3.0, 101325.0 + 1234.5678 * k, 5e-6 + 1e-12 * k, 1e-7 * k, 620e3 + 0.1,
               101325.0);
  test_support::TempDir dir("sysid_csv");
  const std::string path = dir.File("log.csv");
  WriteLogCsv(path, log);
  const SysidLog back = ReadLogCsv(path);
  ASSERT_EQ(back.size(), log.size());
  EXPECT_EQ(back.source, path);
  for (std::size_t k = 0; k < log.size(); ++k) {
    EXPECT_EQ(back.t[k], log.t[k]);
    EXPECT_EQ(back.u[k], log.u[k]);
    EXPECT_EQ(back.p[k], log.p[k]);
    EXPECT_EQ(back.v[k], log.v[k]);
    EXPECT_EQ(back.v_dot[k], log.v_dot[k]);
    EXPECT_EQ(back.p_c[k], log.p_c[k]);
    EXPECT_EQ(back.p_r[k], log.p_r[k]);
  }
}

TEST(SysidLogCsv, ExtraColumnsAnyOrderCommentsAndCrlfAreAccepted) {
  std::string s = "# a comment before the header\r\n";
  s += "note,p_r,v,t,u,extra,p,v_dot,p_c\r\n";
  for (int k = 0; k < 25; ++k)
    s += "nan," + std::string("101325,5e-6,") + std::to_string(0.01 * k) + ",-0.5,hello," + std::to_string(3e5 + k) +
         ",0,6.2e5\r\n";
  s += "\n# trailing comment\n\n";
  const SysidLog log = ParseLogCsv(s, "ok.csv");
  ASSERT_EQ(log.size(), 25u);
  EXPECT_DOUBLE_EQ(log.t[3], 0.03);
  EXPECT_DOUBLE_EQ(log.u[3], -0.5);
  EXPECT_DOUBLE_EQ(log.p[3], 3e5 + 3);
  EXPECT_DOUBLE_EQ(log.p_c[3], 6.2e5);
  EXPECT_DOUBLE_EQ(log.p_r[3], 101325);
}

TEST(SysidLogCsv, MissingColumnsAreNamed) {
  const std::string e = ErrorOf(LogText(30, "t,u,p,v,p_c"));
  EXPECT_NE(e.find("bad.csv:1"), std::string::npos) << e;
  EXPECT_NE(e.find("v_dot, p_r"), std::string::npos) << e;
}

TEST(SysidLogCsv, DuplicateColumnIsAnError) {
  EXPECT_NE(ErrorOf(LogText(30, "t,u,p,v,v_dot,p_c,p_r,p")).find("'p' appears twice"), std::string::npos);
}

TEST(SysidLogCsv, NonMonotoneTimeNamesTheLine) {
  std::string s = LogText(30);
  // Row 10 (line 12) repeats the time of row 9.
  const std::string row10 = std::to_string(10 * 0.005) + ",";
  s.replace(s.find(row10), row10.size(), std::to_string(9 * 0.005) + ",");
  const std::string e = ErrorOf(s);
  EXPECT_NE(e.find("bad.csv:12"), std::string::npos) << e;
  EXPECT_NE(e.find("strictly increase"), std::string::npos) << e;
}

TEST(SysidLogCsv, NanInfAndTextAreRejectedWithLineAndColumn) {
  for (const std::string bad : {"nan", "NaN", "inf", "-inf", "abc", "", "1.0.0", "0x10"}) {
    std::string s = LogText(30);
    // Replace the p of row 4 (line 6): the third field.
    std::size_t line_start = 0;
    for (int i = 0; i < 5; ++i) line_start = s.find('\n', line_start) + 1;
    std::size_t f1 = s.find(',', line_start), f2 = s.find(',', f1 + 1), f3 = s.find(',', f2 + 1);
    s.replace(f2 + 1, f3 - f2 - 1, bad);
    const std::string e = ErrorOf(s);
    EXPECT_NE(e.find("bad.csv:6"), std::string::npos) << bad << ": " << e;
    EXPECT_NE(e.find("column 'p'"), std::string::npos) << bad << ": " << e;
    EXPECT_NE(e.find("finite number"), std::string::npos) << bad << ": " << e;
  }
}

TEST(SysidLogCsv, TooFewRowsIsAnError) {
  EXPECT_NO_THROW(ParseLogCsv(LogText(static_cast<int>(kMinLogRows)), "x"));
  const std::string e = ErrorOf(LogText(static_cast<int>(kMinLogRows) - 1));
  EXPECT_NE(e.find("19 data row(s)"), std::string::npos) << e;
  EXPECT_NE(e.find("at least 20"), std::string::npos) << e;
  EXPECT_NE(ErrorOf("").find("no header"), std::string::npos);
  EXPECT_NE(ErrorOf("t,u,p,v,v_dot,p_c,p_r\n").find("0 data row(s)"), std::string::npos);
}

TEST(SysidLogCsv, WrongFieldCountAndUnphysicalValues) {
  std::string s = LogText(30);
  s += "1.0,0.1,2e5\n";
  EXPECT_NE(ErrorOf(s).find("bad.csv:32: expected 7 fields"), std::string::npos) << ErrorOf(s);

  std::string neg = LogText(30);
  neg.replace(neg.find("200005"), 6, "-20000");
  EXPECT_NE(ErrorOf(neg).find("column 'p' must be > 0"), std::string::npos) << ErrorOf(neg);

  std::string vol = LogText(30);
  vol.replace(vol.find("5e-06"), 5, "0.000");
  EXPECT_NE(ErrorOf(vol).find("column 'v' must be > 0"), std::string::npos) << ErrorOf(vol);

  std::string supply = LogText(30);
  supply.replace(supply.find("620000"), 6, "100000");
  EXPECT_NE(ErrorOf(supply).find("must exceed the room pressure"), std::string::npos) << ErrorOf(supply);
}

TEST(SysidLogCsv, UnreadableFileNamesThePath) {
  try {
    ReadLogCsv("/nonexistent/dir/log.csv");
    FAIL() << "no error";
  } catch (const LogError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/log.csv"), std::string::npos);
  }
}

TEST(SysidLogCsv, GapsSplitTheLogIntoContiguousRuns) {
  SysidLog log;
  for (int k = 0; k < 30; ++k) log.Append(k * 0.005 + (k >= 20 ? 0.01 : 0.0), 0, 2e5, 5e-6, 0, 6e5, 1e5);
  const double med = log.MedianInterval();
  EXPECT_NEAR(med, 0.005, 1e-12);
  EXPECT_TRUE(log.Contiguous(18, med));
  EXPECT_FALSE(log.Contiguous(19, med));  // 15 ms: a dropped pair of samples
  const auto runs = ContiguousRuns(log, 0, log.size());
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0], (std::pair<std::size_t, std::size_t>{0, 19}));
  EXPECT_EQ(runs[1], (std::pair<std::size_t, std::size_t>{20, 29}));
}

TEST(SysidLogCsv, KindPrefixOnTheCommandLine) {
  auto [k1, p1] = ParseLogArgument("sweep:/tmp/a.csv");
  ASSERT_TRUE(k1.has_value());
  EXPECT_EQ(*k1, ExcitationKind::kSweep);
  EXPECT_EQ(p1, "/tmp/a.csv");
  auto [k2, p2] = ParseLogArgument("/tmp/b.csv");
  EXPECT_FALSE(k2.has_value());
  EXPECT_EQ(p2, "/tmp/b.csv");
  auto [k3, p3] = ParseLogArgument("other:c.csv");
  EXPECT_FALSE(k3.has_value());
  EXPECT_EQ(p3, "other:c.csv");
}

}  // namespace
}  // namespace pneuma::sysid
