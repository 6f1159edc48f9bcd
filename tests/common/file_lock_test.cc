// One writer per results file (common/file_lock.h).
#include "pneuma/common/file_lock.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace pneuma {
namespace {

namespace fs = std::filesystem;

TEST(FileLock, SecondHolderRefusesNamingThePid) {
  const fs::path path = fs::temp_directory_path() / ("pneuma_lock_" + std::to_string(::getpid()) + ".jsonl");
  std::ofstream(path) << "{\"solver\":\"x\"}\n";
  int ready[2], done[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(done), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    FileLock lock(path.string(), false);
    char c = 1;
    (void)!::write(ready[1], &c, 1);
    (void)!::read(done[0], &c, 1);
    ::_exit(0);
  }
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  try {
    FileLock second(path.string(), false);
    FAIL() << "a second lock was granted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("pid " + std::to_string(child)), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--wait"), std::string::npos) << e.what();
  }
  (void)!::write(done[1], &c, 1);
  int status = 0;
  ::waitpid(child, &status, 0);
  { FileLock after(path.string(), false); }  // free again once the holder ended
  EXPECT_TRUE(fs::exists(path));            // it existed before: never removed
  fs::remove(path);
}

TEST(FileLock, AFileItCreatedAndLeftEmptyIsRemoved) {
  const fs::path path = fs::temp_directory_path() / ("pneuma_lock_new_" + std::to_string(::getpid()) + ".jsonl");
  fs::remove(path);
  { FileLock lock(path.string(), false); }
  EXPECT_FALSE(fs::exists(path));
}

TEST(FileLock, RefusesANonRegularFile) {
  EXPECT_THROW(FileLock("/dev/null", false), std::runtime_error);  // opened read-only check first: never written
}

}  // namespace
}  // namespace pneuma
