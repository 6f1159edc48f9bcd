// The mpc log's ring and writer (runners/loops/tick_log.h): rows pushed by
// the reply thread reach the file whole and in order while the writer drains
// it concurrently, and every row is either written or counted as dropped (run under ThreadSanitizer in the CI's TSan stage); a ring
// the writer cannot keep up with drops rows and counts them, never blocks.
#include "pneuma/runners/loops/tick_log.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "tests/support/temp_dir.h"

namespace pneuma {
namespace {

namespace fs = std::filesystem;

struct TempDir : pneuma_test::TempDir {
  TempDir() : pneuma_test::TempDir("pneuma_tick_log") {}
};

void PushRow(TickLog& log, uint32_t seq) {
  const double p[2] = {2e5 + seq, 3e5}, u[2] = {0.5, -0.5}, pdes[2] = {2.5e5, 3e5}, th[1] = {0.1}, thd[1] = {0.2};
  log.Push({seq, 0, 0.005f * seq, 10.f, 1.f, 0.5f, 1, 1000u + seq}, {p, u, pdes, th, thd});
}

TEST(TickLog, RowsReachTheFileInOrderWhileTheWriterDrainsOrAreCounted) {
  TempDir d;
  const std::string path = (d.path / "log.jsonl").string();
  constexpr uint32_t kRows = 20000;
  uint64_t written = 0;
  {
    TickLog log(path, false, 2, 1, 256, 0.001);  // small ring, fast writer: they run side by side
    for (uint32_t seq = 0; seq < kRows; ++seq) {
      PushRow(log, seq);
      if (seq % 64 == 0) std::this_thread::yield();
    }
    log.Commit();
    EXPECT_EQ(log.rows_written() + log.rows_dropped(), kRows);
    written = log.rows_written();
  }
  EXPECT_FALSE(fs::exists(path + ".partial"));
  std::ifstream in(path);
  std::string line;
  int64_t last = -1, rows = 0;
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    const int64_t seq = j["seq"];
    ASSERT_GT(seq, last);
    EXPECT_FLOAT_EQ(j["p_kPa"][0].get<float>(), static_cast<float>((2e5 + seq) * 1e-3));
    EXPECT_EQ(j["th_rad"].size(), 1u);
    last = seq;
    ++rows;
  }
  EXPECT_GT(rows, 0);
  EXPECT_EQ(static_cast<uint64_t>(rows), written);
}

TEST(TickLog, AFullRingDropsAndCountsRowsWithoutBlocking) {
  TempDir d;
  const std::string path = (d.path / "log.jsonl").string();
  TickLog log(path, false, 2, 1, 16, 3600.0);  // the writer sleeps: nothing drains before Commit
  for (uint32_t seq = 0; seq < 100; ++seq) PushRow(log, seq);
  EXPECT_EQ(log.rows_dropped(), 100u - 16u);
  log.Commit();
  EXPECT_EQ(log.rows_written(), 16u);
}

}  // namespace
}  // namespace pneuma
