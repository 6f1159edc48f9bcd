// `pneuma sysid` end to end: generated logs in, a file a problem loads out,
// and a planner solving with the fitted model; bad logs fail cleanly.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/problem_file.h"
#include "pneuma/runners/sysid/fit_parametric.h"
#include "pneuma/runners/sysid/log_csv.h"
#include "pneuma/solvers/registry.h"
#include "tests/runners/sysid/sysid_test_support.h"

namespace pneuma::sysid {
namespace {

namespace fs = std::filesystem;
using test_support::CmdResult;
using test_support::RunPneuma;
using test_support::TempDir;

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

/// The three experiments as CSV files in dir.
void WriteExperimentLogs(const TempDir& dir) {
  WriteLogCsv(dir.File("steps.csv"), test_support::SimulateExperiment(ExcitationKind::kSteps, 1, "steps"));
  WriteLogCsv(dir.File("sweep.csv"), test_support::SimulateExperiment(ExcitationKind::kSweep, 2, "sweep"));
  WriteLogCsv(dir.File("random.csv"), test_support::SimulateExperiment(ExcitationKind::kRandom, 3, "random"));
}

/// Plans with the problem: the fitted model must be usable by a solver.
void ExpectPlannable(const ProblemConfig& config) {
  const Problem problem = BuildProblem(config);
  auto solver = MakeSolver("boxddp");
  ASSERT_EQ(solver->ExplainUnsupported(problem), "");
  solver->Setup(problem);
  const SolveResult& r = solver->Solve(problem);
  EXPECT_TRUE(r.status == SolveStatus::kConverged || r.status == SolveStatus::kAcceptable ||
              r.status == SolveStatus::kMaxIterations)
      << StatusName(r.status);
  EXPECT_TRUE(std::isfinite(r.cost));
}

TEST(SysidCli, ParametricParamsFileLoadsIntoAProblemAndPlans) {
  TempDir dir("sysid_cli_param");
  WriteExperimentLogs(dir);
  const CmdResult r = RunPneuma("sysid " + dir.File("steps.csv") + " " + dir.File("sweep.csv") + " " +
                                dir.File("random.csv") + " --model parametric --holdout 0.3 --out " +
                                dir.File("params.yaml") + " --report " + dir.File("report"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("held-out data (" + dir.File("random.csv") + "): fitted"), std::string::npos) << r.output;

  // A problem file naming the params file (relative to the problem file).
  WriteFile(dir.File("problem.yaml"), "problem: chamber-sine\nmodel:\n  kind: parametric\n  params_file: params.yaml\n");
  const ProblemConfig config = LoadProblemFile(dir.File("problem.yaml"));
  // The same fit in process, on the same (exactly round-tripped) logs, gives the same constants.
  std::vector<SysidLog> logs;
  for (const char* name : {"steps.csv", "sweep.csv", "random.csv"}) logs.push_back(ReadLogCsv(dir.File(name)));
  const ParametricParams want = FitParametric(PrepareFitLogs(logs, {}, 0.3)).params;
  const ParametricParams& got = config.parametric;
  EXPECT_DOUBLE_EQ(got.c2, want.c2);
  EXPECT_DOUBLE_EQ(got.c3, want.c3);
  EXPECT_DOUBLE_EQ(got.c4, want.c4);
  EXPECT_DOUBLE_EQ(got.c7, want.c7);
  EXPECT_DOUBLE_EQ(got.c8, want.c8);
  EXPECT_DOUBLE_EQ(got.c9, want.c9);
  EXPECT_DOUBLE_EQ(got.cg, want.cg);
  EXPECT_NE(got.c7, ParametricParams{}.c7);  // not the defaults
  ExpectPlannable(config);

  // The report: every figure, the pages.
  for (const char* f : {"fit.json", "index.html", "report.md", "pressure_0.png", "pressure_2.png", "steady_state.png",
                        "error_histogram.png"})
    EXPECT_TRUE(fs::exists(dir.path() / "report" / f)) << f;
  EXPECT_FALSE(fs::exists(dir.path() / "report" / "areas.png"));  // thin-plate only
}

TEST(SysidCli, ThinPlateResultIsAProblemFileThatPlans) {
  TempDir dir("sysid_cli_tp");
  WriteLogCsv(dir.File("steps.csv"), test_support::SimulateExperiment(ExcitationKind::kSteps, 1, "steps"));
  WriteLogCsv(dir.File("random.csv"), test_support::SimulateExperiment(ExcitationKind::kRandom, 3, "random"));
  const CmdResult r = RunPneuma("sysid steps:" + dir.File("steps.csv") + " " + dir.File("random.csv") +
                                " --model thinplate --out " + dir.File("fit.yaml") + " --report " + dir.File("rep"));
  ASSERT_EQ(r.code, 0) << r.output;
  const ProblemConfig config = LoadProblemFile(dir.File("fit.yaml"));
  EXPECT_EQ(config.model, ModelKind::kThinPlate);
  const ValveParams truth = test_support::TrueValve();
  EXPECT_NEAR(config.thinplate.valve.a_max, truth.a_max, 0.05 * truth.a_max);
  EXPECT_NEAR(config.thinplate.valve.k, truth.k, 0.05 * truth.k);
  EXPECT_NEAR(config.thinplate.valve.u0, truth.u0, 0.05 * truth.u0);
  EXPECT_DOUBLE_EQ(config.volume.volume_cm3, 5.0);
  EXPECT_NEAR(config.pc_kPa, 620.0, 5.0);
  ExpectPlannable(config);
  for (const char* f : {"areas.png", "steady_state.png", "error_histogram.png", "pressure_0.png", "index.html"})
    EXPECT_TRUE(fs::exists(dir.path() / "rep" / f)) << f;
}

TEST(SysidCli, BadLogsFailCleanly) {
  TempDir dir("sysid_cli_bad");
  std::string good = "t,u,p,v,v_dot,p_c,p_r\n";
  for (int k = 0; k < 40; ++k) good += std::to_string(k * 0.005) + ",0.1,200000,5e-06,0,620000,101325\n";
  struct Case {
    const char* name;
    std::string text;
    const char* expect;
  };
  std::string nan_text = good, back_text = good, few = "t,u,p,v,v_dot,p_c,p_r\n0,0,2e5,5e-6,0,6.2e5,1e5\n";
  nan_text.replace(nan_text.find("200000", 200), 6, "nan");
  back_text.replace(back_text.find("\n0.100000,") + 1, 8, "0.050000");
  const Case cases[] = {
      {"missing.csv", "t,u,p,v,p_c,p_r\n0,0,2e5,5e-6,6.2e5,1e5\n", "lacks the required column(s) v_dot"},
      {"nonmonotone.csv", back_text, "time must strictly increase"},
      {"nan.csv", nan_text, "expected a finite number, got 'nan'"},
      {"short.csv", few, "1 data row(s); identification needs at least 20"},
  };
  for (const Case& c : cases) {
    WriteFile(dir.File(c.name), c.text);
    for (const char* model : {"parametric", "thinplate"}) {
      const CmdResult r = RunPneuma("sysid " + dir.File(c.name) + " --model " + model + " --out " + dir.File("o.yaml"));
      EXPECT_NE(r.code, 0) << c.name;
      EXPECT_NE(r.output.find("pneuma: error: " + dir.File(c.name)), std::string::npos) << c.name << ": " << r.output;
      EXPECT_NE(r.output.find(c.expect), std::string::npos) << c.name << ": " << r.output;
      EXPECT_FALSE(fs::exists(dir.File("o.yaml")));
    }
  }
  const CmdResult missing = RunPneuma("sysid " + dir.File("nope.csv") + " --model parametric --out " + dir.File("o.yaml"));
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.output.find("nope.csv: cannot open the log"), std::string::npos) << missing.output;
  // A good log that lacks the experiments the model needs.
  WriteFile(dir.File("good.csv"), good);
  const CmdResult lacking = RunPneuma("sysid " + dir.File("good.csv") + " --model parametric --holdout 0 --out " +
                                      dir.File("o.yaml"));
  EXPECT_NE(lacking.code, 0);
  EXPECT_NE(lacking.output.find("needs a sweep log"), std::string::npos) << lacking.output;
  const CmdResult model = RunPneuma("sysid " + dir.File("good.csv") + " --model linear --out " + dir.File("o.yaml"));
  EXPECT_NE(model.code, 0);
}

}  // namespace
}  // namespace pneuma::sysid
