// Children never outlive pneuma (common/child_process.h).
#include "pneuma/common/child_process.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <string>

namespace pneuma {
namespace {

// Running (a zombie not yet reaped by its new parent has ended).
bool Alive(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return false;
  const auto close = line.rfind(')');
  return close != std::string::npos && close + 2 < line.size() && line[close + 2] != 'Z';
}

// Waits up to ~5 s (a bound, not a timing assert) for pid to disappear.
bool GoneWithin5s(pid_t pid) {
  for (int i = 0; i < 500; ++i) {
    if (!Alive(pid)) return true;
    ::usleep(10000);
  }
  return false;
}

TEST(ChildProcess, ExitStatusAndDescription) {
  ChildProcess c({"/bin/sh", "-c", "exit 3"});
  const int status = c.Wait();
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(DescribeWaitStatus(status), "exit 3");
}

TEST(ChildProcess, DiesWhenItsParentIsKilled) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t parent = ::fork();
  ASSERT_GE(parent, 0);
  if (parent == 0) {  // the "pneuma" process: spawns a long child, reports its pid, waits
    ChildProcess c({"/bin/sleep", "60"});
    const pid_t pid = c.pid();
    (void)!::write(fds[1], &pid, sizeof pid);
    c.Wait();
    ::_exit(0);
  }
  pid_t grandchild = 0;
  ASSERT_EQ(::read(fds[0], &grandchild, sizeof grandchild), static_cast<ssize_t>(sizeof grandchild));
  ASSERT_GT(grandchild, 0);
  ::kill(parent, SIGKILL);
  int status = 0;
  ::waitpid(parent, &status, 0);
  // Killed by PR_SET_PDEATHSIG (a zombie its new parent has not reaped yet
  // counts as gone).
  EXPECT_TRUE(GoneWithin5s(grandchild));
}

TEST(ChildProcess, SigtermIsForwardedAndReRaised) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t parent = ::fork();
  ASSERT_GE(parent, 0);
  if (parent == 0) {
    ChildProcess c({"/bin/sleep", "60"});
    const pid_t pid = c.pid();
    (void)!::write(fds[1], &pid, sizeof pid);
    c.Wait();  // SIGTERM arrives here: forwarded, then re-raised
    ::_exit(0);
  }
  pid_t grandchild = 0;
  ASSERT_EQ(::read(fds[0], &grandchild, sizeof grandchild), static_cast<ssize_t>(sizeof grandchild));
  ::usleep(100000);  // let Wait install its handlers (the test holds either way: PDEATHSIG)
  ::kill(parent, SIGTERM);
  int status = 0;
  ::waitpid(parent, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM) << DescribeWaitStatus(status);
  EXPECT_TRUE(GoneWithin5s(grandchild));
}

}  // namespace
}  // namespace pneuma
