// compare's entries on two worker threads (RunStudy with jobs = 2, as
// `pneuma compare --jobs 2`): every entry lands once, whole, with the cost of
// the serial run. scripts/ci_sanitize.sh runs it under ThreadSanitizer: the
// workers share the output file, the progress line, the entry counter and
// the problem and solver registries.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <string>

#include "pneuma/runners/studies/compare.h"
#include "pneuma/runners/studies/result_reader.h"
#include "pneuma/runners/studies/study.h"

namespace pneuma {
namespace {

std::map<std::string, double> CostByKey(const std::string& path, int* lines) {
  const ResultFile f = ReadResultFile(path);
  EXPECT_TRUE(f.warnings.empty()) << f.warnings.front();
  *lines = static_cast<int>(f.lines.size());
  std::map<std::string, double> cost;
  for (const auto& l : f.lines) {
    EXPECT_EQ(l.value("status", ""), "converged") << l.value("problem", "") << " " << l.value("solver", "");
    cost[l.value("key", "")] = l.value("cost", -1.0);
  }
  return cost;
}

TEST(CompareJobs, TwoThreadsWriteEveryEntryOnceWithTheSerialCosts) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("pneuma_compare_jobs_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  StudySpec spec;
  AddStudyProblem(spec, "chamber-sine");
  AddStudyProblem(spec, "chamber-steps");
  spec.solvers = {"boxddp", "ipopt-ms"};  // Ipopt too: its solves share a process-wide lock
  spec.repeat = 2;
  const std::vector<StudyEntry> entries = EnumerateEntries(spec);
  ASSERT_EQ(entries.size(), 8u);
  RunOptions serial;
  serial.progress = false;
  serial.out = (dir / "serial.jsonl").string();
  RunOptions parallel = serial;
  parallel.out = (dir / "parallel.jsonl").string();
  parallel.jobs = 2;
  EXPECT_EQ(RunStudy(spec, entries, serial).ran, 8);
  EXPECT_EQ(RunStudy(spec, entries, parallel).ran, 8);
  int serial_lines = 0, parallel_lines = 0;
  const auto want = CostByKey(serial.out, &serial_lines);
  const auto got = CostByKey(parallel.out, &parallel_lines);
  EXPECT_EQ(parallel_lines, 8) << "one whole line per entry, none twice";
  ASSERT_EQ(got.size(), 8u);
  for (const auto& [key, cost] : want) {
    ASSERT_TRUE(got.count(key)) << key;
    EXPECT_EQ(got.at(key), cost) << key << ": the same solve on a worker thread";
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pneuma
