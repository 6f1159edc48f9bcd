// What the fuzzers found, as clear errors: each input that once hung, hit
// undefined behaviour or was accepted although it could not be used now
// fails with the loader's own error naming the key (the inputs themselves
// are in tests/fuzz/corpus/*/regress_*, replayed by corpus_replay_test.cc).
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/problem_file.h"
#include "pneuma/runners/studies/result_reader.h"
#include "pneuma/runners/sysid/log_csv.h"
#include "pneuma/runners/studies/study.h"

namespace pneuma {
namespace {

std::string ProblemError(const std::string& text) {
  try {
    ParseProblemYaml(text, "bad.yaml");
  } catch (const ProblemFileError& e) {
    return e.what();
  }
  return "(accepted)";
}

std::string LoadStudyError(const std::string& path) {
  try {
    LoadStudyFile(path);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(accepted)";
}

std::string StudyError(const std::string& text) {
  try {
    ParseStudyYaml(text, "study.yaml", "/nonexistent");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(accepted)";
}

#define EXPECT_CONTAINS(text, part) EXPECT_NE(std::string(text).find(part), std::string::npos) << (text)

// yaml-cpp 0.7's LoadAll looped forever, allocating, on a token that starts no value.
TEST(FuzzFindings, StrayCommaIsMalformedYamlNotAHang) {
  EXPECT_CONTAINS(ProblemError(",A"), "bad.yaml: malformed YAML at line 1, column 1");
  EXPECT_CONTAINS(ProblemError("problem: chamber-sine\n---\n,A"), "bad.yaml: malformed YAML at line 3, column 1");
  EXPECT_CONTAINS(StudyError(",A"), "study.yaml: malformed YAML at line 1, column 1: unexpected token");
  // Several real documents are still counted.
  EXPECT_CONTAINS(ProblemError("a: 1\n---\nb: 2\n---\nc: 3\n"), "expected one YAML document, got 3");
}

// Sampling t0 + k*dt or kPa -> Pa overflowed to inf, and a step index past
// 2^64 was cast from double (undefined behaviour).
TEST(FuzzFindings, AbsurdMagnitudesAreRejectedWithTheKey) {
  EXPECT_CONTAINS(ProblemError("horizon: {dt: 1.0e308, N: 10}\n"),
                  "bad.yaml: horizon.dt: expected a finite number > 0 (s) of magnitude at most 1e12, got 1.0e308");
  EXPECT_CONTAINS(ProblemError("supply: {pc_kPa: 2e305}\n"), "supply.pc_kPa: expected a finite number > 0");
  EXPECT_CONTAINS(ProblemError("horizon: {t0: -1.0e13}\n"), "horizon.t0: expected a finite number (s) of magnitude at most 1e12");
  EXPECT_EQ(ProblemError("horizon: {t0: 1.0e12}\n"), "(accepted)");
  // Far times with tiny holds stay defined: one segment, a constant level.
  const ProblemConfig c = ParseProblemYaml("problem: chamber-steps\nhorizon: {t0: 1.0e11, N: 3}\nreference: {hold_s: 1.0e-9}\n", "x");
  const Problem p = BuildProblem(c);
  ASSERT_EQ(p.ref.size(), 4u);
  EXPECT_EQ(p.ref[0], p.ref[3]);
}

TEST(FuzzFindings, HandHorizonIsCappedByMemory) {
  EXPECT_CONTAINS(ProblemError("problem: hand-40\nhorizon: {N: 1000000}\n"),
                  "bad.yaml: horizon.N: expected N * hand.n_act <= 2000000 for a hand problem");
  EXPECT_EQ(ProblemError("problem: hand-40\nhorizon: {N: 50000}\n"), "(accepted)");
  EXPECT_CONTAINS(ProblemError("problem: hand-40\nhorizon: {N: 50000}\nhand: {n_act: 41}\n"), "got 50000 * 41");
}

// Issue 16: a 52 MB study file died with std::bad_alloc naming nothing.
TEST(FuzzFindings, StudyFilesAreBoundedLikeProblemFiles) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("pneuma_study_bound_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path big = dir / "big.yaml";
  std::ofstream(big) << "name: x\n";
  fs::resize_file(big, 52u << 20);
  std::string e;
  try {
    LoadStudyFile(big.string());
  } catch (const std::invalid_argument& ex) {
    e = ex.what();
  }
  EXPECT_CONTAINS(e, big.string() + ": cannot read the study file: file too large (54525952 bytes, at most 16777216");
  EXPECT_CONTAINS(LoadStudyError("/dev/zero"), "/dev/zero: cannot read the study file: not a regular file");
  std::string many = "solvers: [";
  for (int i = 0; i < 200000; ++i) many += "ilqg, ";
  EXPECT_CONTAINS(StudyError(many + "ilqg]\n"), "study.yaml: YAML too large at line 1");
  fs::remove_all(dir);
}

TEST(FuzzFindings, StudyKeysAndValuesAreNamed) {
  EXPECT_CONTAINS(StudyError("[a]: 1\n"), "study.yaml: expected a key name, got a sequence as a key (line 1)");
  EXPECT_CONTAINS(StudyError("repeat: 1\nrepeat: 2\n"), "study.yaml: repeat: duplicate key");
  EXPECT_CONTAINS(StudyError("repeat: 1001\n"), "study.yaml: repeat: expected an integer in [1, 1000], got 1001");
  EXPECT_CONTAINS(StudyError("repeat: [3]\n"), "study.yaml: repeat: expected an integer in [1, 1000], got a sequence");
  EXPECT_CONTAINS(StudyError("name: {a: 1}\n"), "study.yaml: name: expected a string, got a mapping");
  EXPECT_CONTAINS(StudyError("solvers: [nope]\n"), "study.yaml: solvers: unknown solver 'nope'");
  EXPECT_CONTAINS(StudyError("settings: {ilqg: {max_iterations: [1]}}\n"),
                  "study.yaml: settings.ilqg.max_iterations: expected a scalar value");
  EXPECT_EQ(StudyError("problems: [chamber-sine]\nsolvers: [ilqg]\nrepeat: 1000\n"), "(accepted)");
}

// Lines whose fields have the wrong type broke their readers (a float
// entry_index cast to int, a numeric key read as a string): dropped, named.
TEST(FuzzFindings, ResultLinesWithWrongFieldTypesAreDroppedWithAWarning) {
  const ResultFile f = ParseResultText(
      "{\"key\":\"a\",\"iterations\":3}\n"
      "{\"key\":5}\n"
      "{\"entry_index\":1e300}\n"
      "{\"study\":{\"n_entries\":99999999999}}\n"
      "{\"study\":[]}\n"
      "{\"iterations\":2.5}\n"
      "{\"cost\":null,\"solve_time_s\":0.1}\n",
      "r.jsonl");
  ASSERT_EQ(f.lines.size(), 2u);
  ASSERT_EQ(f.warnings.size(), 5u);
  EXPECT_CONTAINS(f.warnings[0], "r.jsonl:2: dropped a result line: 'key' is not a string");
  EXPECT_CONTAINS(f.warnings[1], "r.jsonl:3: dropped a result line: 'entry_index' is not an integer");
  EXPECT_CONTAINS(f.warnings[2], "r.jsonl:4: dropped a result line: 'study.n_entries' is not an integer in [0, 10000000]");
  EXPECT_CONTAINS(f.warnings[3], "r.jsonl:5: dropped a result line: 'study' is not an object");
  EXPECT_CONTAINS(f.warnings[4], "r.jsonl:6: dropped a result line: 'iterations' is not an integer");
}

// Two finite times 2e308 s apart made the median interval inf.
TEST(FuzzFindings, LogTimeStepMustBeFinite) {
  try {
    sysid::ParseLogCsv("t,u,p,v,v_dot,p_c,p_r\n-1e308,0,1,1,0,2,1\n1e308,0,1,1,0,2,1\n", "log.csv", 2);
    ADD_FAILURE() << "accepted";
  } catch (const sysid::LogError& e) {
    EXPECT_CONTAINS(e.what(), "log.csv:3: time step from t = -1e+308 s to t = 1e+308 s is not a finite number of seconds");
  }
}

}  // namespace
}  // namespace pneuma
