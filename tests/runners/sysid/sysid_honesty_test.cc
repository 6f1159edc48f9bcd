// Identification never passes off a failure as a fit: an impossible reading is
// refused where it stands (file, line, column), and a fit whose solve fails
// is an error that writes nothing.
#include <gtest/gtest.h>
#include <fmt/format.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "pneuma/runners/sysid/log_csv.h"
#include "pneuma/runners/sysid/sysid_run.h"
#include "tests/runners/sysid/sysid_test_support.h"

namespace pneuma::sysid {
namespace {

namespace fs = std::filesystem;
using test_support::CmdResult;
using test_support::RunPneuma;
using test_support::TempDir;

/// A random-kind log from the true plant with row `bad` (0-based data row) given pressure p_bad.
std::string LogWithPressure(std::size_t bad, const std::string& p_bad) {
  const SysidLog L = test_support::SimulateExperiment(ExcitationKind::kRandom, 3, "random");
  std::string s = "t,u,p,v,v_dot,p_c,p_r\n";
  for (std::size_t k = 0; k < L.size(); ++k)
    s += fmt::format("{},{},{},{},{},{},{}\n", L.t[k], L.u[k], k == bad ? p_bad : fmt::format("{}", L.p[k]), L.v[k],
                     L.v_dot[k], L.p_c[k], L.p_r[k]);
  return s;
}

std::string ErrorOf(const std::string& text) {
  try {
    ParseLogCsv(text, "log.csv");
  } catch (const LogError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(SysidHonesty, AbsurdPressureIsRefusedWithLineAndColumn) {
  // Row 41 of the data is line 43 of the file (the header is line 1).
  const std::string e = ErrorOf(LogWithPressure(41, "1e300"));
  EXPECT_NE(e.find("log.csv:43: column 'p' (field 3): chamber pressure 1e+300 Pa is not physical"), std::string::npos)
      << e;
  EXPECT_NE(e.find("10 p_c"), std::string::npos) << e;
  const std::string low = ErrorOf(LogWithPressure(5, "5000"));  // below 0.1 p_r
  EXPECT_NE(low.find("log.csv:7: column 'p' (field 3): chamber pressure 5000 Pa is not physical"), std::string::npos)
      << low;
}

TEST(SysidHonesty, ImpossibleSupplyRoomAndVolumeAreRefused) {
  const std::string head = "t,u,p,v,v_dot,p_c,p_r\n";
  EXPECT_NE(ErrorOf(head + "0,0,2e5,5e-6,0,6.2e5,50\n").find("column 'p_r' (field 7): room pressure 50 Pa"),
            std::string::npos);
  EXPECT_NE(ErrorOf(head + "0,0,2e5,5e-6,0,1e9,1e5\n").find("column 'p_c' (field 6): supply pressure "),
            std::string::npos);
  EXPECT_NE(ErrorOf(head + "0,0,2e5,3,0,6.2e5,1e5\n").find("column 'v' (field 4): chamber volume 3 m^3"),
            std::string::npos);
}

TEST(SysidHonesty, The1e300PascalLogFailsTheCommandAndWritesNothing) {
  const TempDir dir("sysid_1e300");
  WriteLogCsv(dir.File("sweep.csv"), test_support::SimulateExperiment(ExcitationKind::kSweep, 2, "sweep"));
  std::ofstream(dir.File("random.csv")) << LogWithPressure(100, "1e300");
  const CmdResult r = RunPneuma("sysid sweep:" + dir.File("sweep.csv") + " random:" + dir.File("random.csv") +
                                " --model parametric --out " + dir.File("o.yaml"));
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(dir.File("random.csv") + ":102: column 'p' (field 3)"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("wrote"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir.File("o.yaml")));
}

TEST(SysidHonesty, AFailedSolveIsAnErrorNamingTheStageAndWritesNothing) {
  const TempDir dir("sysid_fail");
  WriteLogCsv(dir.File("sweep.csv"), test_support::SimulateExperiment(ExcitationKind::kSweep, 2, "sweep"));
  WriteLogCsv(dir.File("random.csv"), test_support::SimulateExperiment(ExcitationKind::kRandom, 3, "random"));
  SysidOptions o;
  o.logs = {"sweep:" + dir.File("sweep.csv"), "random:" + dir.File("random.csv")};
  o.model = SysidModel::kParametric;
  o.out = dir.File("o.yaml");
  o.parametric.ls.max_iterations = 1;  // Ipopt stops before it converges: Maximum_Iterations_Exceeded
  std::string what;
  try {
    RunSysid(o);
  } catch (const SysidFitError& e) {
    what = e.what();
  }
  EXPECT_NE(what.find("sysid: the parametric fit failed, nothing written: stage 'steady state s(u): c2, c3, c4 on the "
                      "sweep' failed: Ipopt returned Maximum_Iterations_Exceeded"),
            std::string::npos)
      << what;
  EXPECT_EQ(what.find('\n'), std::string::npos) << what;  // one line
  EXPECT_FALSE(fs::exists(dir.File("o.yaml")));

  // The thin-plate fit likewise (its first failure: a stage-A level).
  WriteLogCsv(dir.File("steps.csv"), test_support::SimulateExperiment(ExcitationKind::kSteps, 1, "steps"));
  o.logs = {"steps:" + dir.File("steps.csv")};
  o.model = SysidModel::kThinPlate;
  o.thinplate.ls.max_iterations = 1;
  what.clear();
  try {
    RunSysid(o);
  } catch (const SysidFitError& e) {
    what = e.what();
  }
  EXPECT_NE(what.find("sysid: the thinplate fit failed, nothing written: stage 'port areas at u = "), std::string::npos)
      << what;
  EXPECT_NE(what.find("Maximum_Iterations_Exceeded"), std::string::npos) << what;
  EXPECT_FALSE(fs::exists(dir.File("o.yaml")));
}

}  // namespace
}  // namespace pneuma::sysid
