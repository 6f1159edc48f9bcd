#pragma once
// Child processes (the Python reports, the rig of `experiment hand`) never
// outlive pneuma: fork + exec (no shell, no std::system), the child in its
// own process group with PR_SET_PDEATHSIG = SIGKILL (so even a SIGKILL of
// pneuma takes it down), and SIGINT / SIGTERM received while waiting for it
// forwarded to its group, then re-raised in pneuma once the child is gone.
//
// PR_SET_PDEATHSIG fires when the spawning *thread* ends: spawn from a thread
// that lives as long as the child should (the main thread).
#include <sys/types.h>

#include <string>
#include <vector>

namespace pneuma {

struct ChildOptions {
  bool stdout_to_null = false;  ///< the reports print paths pneuma prints itself
  std::string stderr_path;      ///< non-empty: the child's stderr goes to this file
};

class ChildProcess {
 public:
  /// argv[0] is the program path (exec'd directly). Throws
  /// std::runtime_error naming it when fork or exec fails.
  ChildProcess(const std::vector<std::string>& argv, const ChildOptions& options = {});
  /// Still running: SIGTERM to its group, then SIGKILL after 2 s, and reaped.
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  /// Waits for the child, forwarding SIGINT / SIGTERM to it meanwhile; when
  /// one arrived, re-raises it here after the child ended. Returns the
  /// waitpid status.
  int Wait();
  /// Ends the child now (SIGTERM, SIGKILL after 2 s) and reaps it.
  void Terminate();

 private:
  pid_t pid_ = -1;
};

/// "exit 3", "killed by signal 15 (Terminated)".
std::string DescribeWaitStatus(int status);

}  // namespace pneuma
