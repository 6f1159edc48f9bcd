// Output files appear whole or not at all, never replace what was created
// meanwhile, and --force replaces regular files only (common/output_file.h).
#include "pneuma/common/output_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <vector>
#include <fstream>
#include <sstream>

#include "pneuma/common/input_file.h"
#include "pneuma/common/staged_folder.h"
#include "tests/support/temp_dir.h"

namespace pneuma {
namespace {

namespace fs = std::filesystem;

struct TempDir : pneuma_test::TempDir {
  TempDir() : pneuma_test::TempDir("pneuma_output_file") {}
};

std::string Slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int EntriesIn(const fs::path& dir) {
  int n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

TEST(OutputFile, AppearsOnlyOnCommitAndWhole) {
  TempDir d;
  const std::string path = d.File("out.txt");
  {
    OutputFile f(path, false);
    f.Write(std::string(200000, 'x'));  // more than one buffer
    EXPECT_FALSE(fs::exists(path));
    f.Commit();
  }
  EXPECT_EQ(Slurp(path), std::string(200000, 'x'));
  EXPECT_EQ(EntriesIn(d.path), 1);  // no temporary left beside it
}

TEST(OutputFile, UncommittedLeavesNothing) {
  TempDir d;
  {
    OutputFile f(d.File("out.txt"), false);
    f.Write("partial");
  }
  EXPECT_EQ(EntriesIn(d.path), 0);
}

TEST(OutputFile, TailableIsReadableWhileWrittenAndMovedAtCommit) {
  TempDir d;
  const std::string path = d.File("log.jsonl"), partial = PartialName(path);
  {
    OutputFile f(path, false, WhileWriting::kTailable);
    f.Write("row 1\n");
    EXPECT_EQ(Slurp(partial), "");  // buffered
    ASSERT_TRUE(f.Flush());
    EXPECT_EQ(Slurp(partial), "row 1\n");  // what `tail -f` sees
    EXPECT_FALSE(fs::exists(path));
    f.Write("row 2\n");
    f.Commit();
  }
  EXPECT_EQ(Slurp(path), "row 1\nrow 2\n");
  EXPECT_FALSE(fs::exists(partial));
  EXPECT_EQ(EntriesIn(d.path), 1);
}

TEST(OutputFile, TailableUncommittedLeavesNothing) {
  TempDir d;
  {
    OutputFile f(d.File("log.jsonl"), false, WhileWriting::kTailable);
    f.Write("row\n");
    ASSERT_TRUE(f.Flush());
  }
  EXPECT_EQ(EntriesIn(d.path), 0);
}

TEST(OutputFile, AKilledRunsPartialIsKeptUnlessForced) {
  TempDir d;
  const std::string path = d.File("log.jsonl"), partial = PartialName(path);
  { std::ofstream(partial) << "the killed run's rows\n"; }
  try {
    OutputFile f(path, false, WhileWriting::kTailable);
    FAIL() << "a leftover .partial must be refused";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(partial), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
  }
  EXPECT_EQ(Slurp(partial), "the killed run's rows\n");
  OutputFile f(path, true, WhileWriting::kTailable);
  f.Write("new\n");
  f.Commit();
  EXPECT_EQ(Slurp(path), "new\n");
  EXPECT_FALSE(fs::exists(partial));
}

TEST(OutputFile, FileCreatedMeanwhileIsNotOverwritten) {
  TempDir d;
  const std::string path = d.File("out.txt");
  OutputFile f(path, false);
  f.Write("ours\n");
  std::ofstream(path) << "theirs\n";  // appears while the command runs
  try {
    f.Commit();
    FAIL() << "committed over a file created meanwhile";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("appeared while the command ran"), std::string::npos) << e.what();
  }
  EXPECT_EQ(Slurp(path), "theirs\n");
  EXPECT_EQ(EntriesIn(d.path), 1);
}

TEST(OutputFile, ForceReplacesARegularFile) {
  TempDir d;
  const std::string path = d.File("out.txt");
  std::ofstream(path) << "old\n";
  WriteFileAtomic(path, "new\n", true);
  EXPECT_EQ(Slurp(path), "new\n");
  EXPECT_EQ(EntriesIn(d.path), 1);
}

TEST(OutputFile, ForceNeverReplacesAFifoOrAFolder) {
  TempDir d;
  const std::string fifo = d.File("fifo"), folder = d.File("folder");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  fs::create_directory(folder);
  for (const std::string& p : {fifo, folder}) {
    EXPECT_THROW(CheckOutputPath(p, true), std::invalid_argument) << p;
    EXPECT_THROW(WriteFileAtomic(p, "x", true), std::runtime_error) << p;
  }
  struct stat st {};
  ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  EXPECT_TRUE(fs::is_directory(folder));
  EXPECT_EQ(EntriesIn(d.path), 2);
}

TEST(OutputFile, ForceNeverReplacesACharacterDevice) {
  TempDir d;
  const std::string dev = d.File("full");
  // Our own /dev/full (1:7) in the temp folder: the real one is never touched.
  if (::mknod(dev.c_str(), S_IFCHR | 0600, makedev(1, 7)) != 0) GTEST_SKIP() << "mknod needs root";
  try {
    WriteFileAtomic(dev, "x", true);
    FAIL() << "replaced a character device";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("character device"), std::string::npos) << e.what();
  }
  struct stat st {};
  ASSERT_EQ(::lstat(dev.c_str(), &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
  EXPECT_EQ(EntriesIn(d.path), 1);
}

TEST(OutputFile, MissingFolderIsRefusedBeforeTheWork) {
  TempDir d;
  const std::string path = d.File("missing/out.json");
  try {
    CheckOutputPath(path, false);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos) << e.what();
  }
  EXPECT_THROW(OutputFile(path, false), std::runtime_error);
}

TEST(OutputFile, ExistingFileWithoutForceIsRefused) {
  TempDir d;
  const std::string path = d.File("out.txt");
  std::ofstream(path) << "keep\n";
  EXPECT_THROW(CheckOutputPath(path, false), std::invalid_argument);
  EXPECT_NO_THROW(CheckOutputPath(path, true));
}

TEST(InputFile, RefusesDevicesAndFifosAndCapsTheSize) {
  TempDir d;
  const std::string fifo = d.File("fifo"), big = d.File("big.txt");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  try {
    ReadInputFile(fifo, 1000, "log");
    FAIL();
  } catch (const InputFileError& e) {
    EXPECT_NE(std::string(e.what()).find("a FIFO, not a regular file"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadInputFile("/dev/zero", 1000, "log"), InputFileError);  // read only, never written
  std::ofstream(big) << std::string(2000, 'a');
  EXPECT_THROW(ReadInputFile(big, 1000, "log"), InputFileError);
  EXPECT_EQ(ReadInputFile(big, 2000, "log").size(), 2000u);
  EXPECT_FALSE(ReadInputFileIfExists(d.File("none"), 10, "log").has_value());
}

}  // namespace
}  // namespace pneuma

namespace pneuma {
namespace {

TEST(StagedFolder, ANewFolderAppearsWholeAtCommit) {
  TempDir d;
  const std::string dir = d.File("report");
  {
    StagedFolder s(dir, {"index.html"}, false);
    std::ofstream(s.path() + "/index.html") << "page";
    std::ofstream(s.path() + "/fig.png") << "png";
    EXPECT_FALSE(fs::exists(dir));
    s.Commit();
  }
  EXPECT_EQ(Slurp(dir + "/index.html"), "page");
  EXPECT_EQ(Slurp(dir + "/fig.png"), "png");
  EXPECT_EQ(EntriesIn(d.path), 1);  // no staging folder left beside it
  EXPECT_EQ(EntriesIn(dir), 2);
}

TEST(StagedFolder, UncommittedLeavesTheFolderAsItWas) {
  TempDir d;
  const std::string dir = d.File("report");
  { StagedFolder s(dir, {"index.html"}, false); std::ofstream(s.path() + "/index.html") << "half"; }
  EXPECT_EQ(EntriesIn(d.path), 0);
  fs::create_directory(dir);
  std::ofstream(dir + "/index.html") << "old";
  { StagedFolder s(dir, {"index.html"}, true); std::ofstream(s.path() + "/index.html") << "half"; }
  EXPECT_EQ(Slurp(dir + "/index.html"), "old");
  EXPECT_EQ(EntriesIn(dir), 1);  // the staging folder inside it is gone
}

TEST(StagedFolder, AGuardedFileIsReplacedOnlyWithForce) {
  TempDir d;
  const std::string dir = d.File("report");
  fs::create_directory(dir);
  std::ofstream(dir + "/index.html") << "old";
  {
    StagedFolder s(dir, {"index.html"}, false);
    std::ofstream(s.path() + "/index.html") << "new";
    EXPECT_THROW(s.Commit(), std::runtime_error);
  }
  EXPECT_EQ(Slurp(dir + "/index.html"), "old");
  StagedFolder s(dir, {"index.html"}, true);
  std::ofstream(s.path() + "/index.html") << "new";
  s.Commit();
  EXPECT_EQ(Slurp(dir + "/index.html"), "new");
  EXPECT_EQ(EntriesIn(dir), 1);
}

}  // namespace
}  // namespace pneuma

namespace pneuma {
namespace {

TEST(OutputFile, CommitTogetherPublishesAllOrNone) {
  TempDir d;
  std::vector<std::unique_ptr<OutputFile>> files;
  std::vector<OutputFile*> all;
  for (const char* name : {"a.csv", "b.csv", "c.csv"}) {
    files.push_back(std::make_unique<OutputFile>(d.File(name), false));
    files.back()->Write(std::string(name) + "\n");
    all.push_back(files.back().get());
  }
  { std::ofstream(d.File("c.csv")) << "appeared meanwhile\n"; }  // the last move will fail
  try {
    CommitTogether(all);
    FAIL() << "c.csv appeared meanwhile: the set must not be published";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("c.csv"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("withdrawn"), std::string::npos) << e.what();
  }
  files.clear();
  EXPECT_FALSE(fs::exists(d.File("a.csv")));
  EXPECT_FALSE(fs::exists(d.File("b.csv")));
  EXPECT_EQ(Slurp(d.File("c.csv")), "appeared meanwhile\n");
  EXPECT_EQ(EntriesIn(d.path), 1);  // no temporaries left

  std::vector<std::unique_ptr<OutputFile>> again;
  std::vector<OutputFile*> set;
  for (const char* name : {"a.csv", "b.csv"}) {
    again.push_back(std::make_unique<OutputFile>(d.File(name), false));
    again.back()->Write("x\n");
    set.push_back(again.back().get());
  }
  CommitTogether(set);
  EXPECT_EQ(Slurp(d.File("a.csv")), "x\n");
  EXPECT_EQ(Slurp(d.File("b.csv")), "x\n");
}

}  // namespace
}  // namespace pneuma
