// The adapt log streamed while the run goes on (docs/adaptation.md "The adapt
// log"): LOG.partial holds the header and every row appended so far, Commit
// moves it to LOG with the same text AdaptLogCsv gives, an existing log is
// refused before anything is written, and a row cut short is refused on
// reading back, naming the file and the line.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "pneuma/common/output_file.h"
#include "pneuma/runners/adapt/adapt_log.h"
#include "tests/support/temp_dir.h"

namespace pneuma {
namespace {

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void Spit(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

// Rows of every outcome, with NaN fields and a reason holding commas and quotes.
std::vector<AdaptCandidate> Rows(int n) {
  std::vector<AdaptCandidate> rows;
  for (int i = 0; i < n; ++i) {
    AdaptCandidate c;
    c.t = 10.0 + 2.5 * i;
    c.actuator = i % 2;
    c.outcome = static_cast<AdaptOutcome>(i % 4);
    c.params.c7 = 40.0 + i;
    c.heldout_before_kpa = 5.0 / (i + 1);
    c.heldout_after_kpa = i % 3 == 0 ? std::nan("") : 4.0;
    c.train_rows = 3000 + static_cast<std::size_t>(i);
    c.refit_ms = 50.0 + i;
    c.reason = i % 4 == 0 ? "" : "not better: \"held-out\", a, b";
    rows.push_back(c);
  }
  return rows;
}

std::string ExpectThrowMessage(const std::string& path, int actuator) {
  try {
    ReadAdaptedConstants(path, actuator);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error reading " << path;
  return "";
}

TEST(AdaptLogWriter, StreamsEveryRowAndCommitsTheSameTextAsAdaptLogCsv) {
  pneuma_test::TempDir dir("adapt_log_stream");
  const std::string path = dir.File("adapt.csv");
  const std::vector<AdaptCandidate> rows = Rows(9);
  AdaptLogWriter log(path, false);
  EXPECT_EQ(Slurp(PartialName(path)), AdaptLogHeaderLine()) << "the header is written when the file opens";
  std::vector<AdaptCandidate> so_far;
  for (const AdaptCandidate& c : rows) {
    log.Append(c);
    so_far.push_back(c);
    // While the run goes on: the partial file is the log of the rows so far, whole rows only.
    EXPECT_EQ(Slurp(PartialName(path)), AdaptLogCsv(so_far)) << so_far.size();
    EXPECT_FALSE(std::filesystem::exists(path));
  }
  EXPECT_EQ(log.rows(), rows.size());
  log.Commit();
  EXPECT_EQ(Slurp(path), AdaptLogCsv(rows));
  EXPECT_FALSE(std::filesystem::exists(PartialName(path)));
}

TEST(AdaptLogWriter, AnEmptyRunCommitsTheHeaderAlone) {
  pneuma_test::TempDir dir("adapt_log_empty");
  const std::string path = dir.File("adapt.csv");
  AdaptLogWriter log(path, false);
  log.Commit();
  EXPECT_EQ(Slurp(path), AdaptLogCsv({}));
}

TEST(AdaptLogWriter, NotCommittedRemovesThePartialFile) {
  pneuma_test::TempDir dir("adapt_log_abandon");
  const std::string path = dir.File("adapt.csv");
  {
    AdaptLogWriter log(path, false);
    log.Append(Rows(1)[0]);
  }
  EXPECT_FALSE(std::filesystem::exists(PartialName(path)));
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(AdaptLogWriter, AnExistingLogIsRefusedBeforeAnythingIsWrittenUnlessForced) {
  pneuma_test::TempDir dir("adapt_log_exists");
  const std::string path = dir.File("adapt.csv");
  Spit(path, "an earlier run's log\n");
  try {
    AdaptLogWriter log(path, false);
    FAIL() << "an existing log was not refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(path + " exists"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(PartialName(path)));
  EXPECT_EQ(Slurp(path), "an earlier run's log\n");
  AdaptLogWriter forced(path, true);
  forced.Append(Rows(1)[0]);
  forced.Commit();
  EXPECT_EQ(Slurp(path), AdaptLogCsv(Rows(1)));
}

TEST(AdaptLogWriter, AKilledRunsPartialFileIsRefusedUnlessForced) {
  pneuma_test::TempDir dir("adapt_log_left");
  const std::string path = dir.File("adapt.csv");
  Spit(PartialName(path), AdaptLogCsv(Rows(2)));
  EXPECT_THROW(AdaptLogWriter(path, false), std::runtime_error);
  EXPECT_EQ(Slurp(PartialName(path)), AdaptLogCsv(Rows(2)));
  AdaptLogWriter forced(path, true);
  EXPECT_EQ(Slurp(PartialName(path)), AdaptLogHeaderLine());
}

// What a SIGKILL leaves (LOG.partial, every row whole) reads back as a log.
TEST(AdaptLogRead, APartialFileReadsBackLikeTheLog) {
  pneuma_test::TempDir dir("adapt_log_partial");
  const std::string path = dir.File("adapt.csv");
  AdaptLogWriter log(path, false);
  for (const AdaptCandidate& c : Rows(5)) log.Append(c);
  const AdaptedFromLog got = ReadAdaptedConstants(PartialName(path), 0);
  // Actuator 0's rows: 0 accepted, 2 reverted, 4 accepted (the last: c7 44).
  EXPECT_EQ(got.swaps, 2);
  EXPECT_EQ(got.reverts, 1);
  EXPECT_DOUBLE_EQ(got.params.c7, 44.0);
}

TEST(AdaptLogRead, ALastLineWithoutItsNewlineIsRefusedNamingFileAndLine) {
  pneuma_test::TempDir dir("adapt_log_cut");
  const std::string path = dir.File("adapt.csv.partial");
  std::string text = AdaptLogCsv(Rows(3));
  text.pop_back();  // the third row (line 4) without its newline: its fields still parse
  Spit(path, text);
  const std::string why = ExpectThrowMessage(path, 0);
  EXPECT_NE(why.find(path + ": line 4: the last line has no newline"), std::string::npos) << why;
  Spit(path, text.substr(0, text.size() - 12));  // cut inside the reason
  EXPECT_NE(ExpectThrowMessage(path, 0).find(path + ": line 4: the last line has no newline"), std::string::npos);
  Spit(path, AdaptLogHeaderLine().substr(0, AdaptLogHeaderLine().size() - 1));
  EXPECT_NE(ExpectThrowMessage(path, 0).find(path + ": line 1: the last line has no newline"), std::string::npos);
}

}  // namespace
}  // namespace pneuma
