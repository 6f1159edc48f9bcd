#include "pneuma/common/child_process.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <stdexcept>

namespace pneuma {
namespace {

std::atomic<pid_t> g_forward_group{0};
std::atomic<int> g_forwarded{0};

void ForwardSignal(int sig) {
  const pid_t g = g_forward_group.load();
  if (g > 0) ::kill(-g, sig);
  g_forwarded = sig;
}

// In the forked child: only async-signal-safe calls until exec.
[[noreturn]] void ExecChild(char* const* argv, const ChildOptions& o, const char* err_path, pid_t parent) {
  ::setpgid(0, 0);
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) ::_exit(127);  // the parent died before prctl
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  ::sigaction(SIGINT, &dfl, nullptr);
  ::sigaction(SIGTERM, &dfl, nullptr);
  sigset_t none;
  sigemptyset(&none);
  ::sigprocmask(SIG_SETMASK, &none, nullptr);
  if (o.stdout_to_null) {
    const int fd = ::open("/dev/null", O_WRONLY);
    if (fd >= 0) ::dup2(fd, 1);
  }
  if (err_path) {
    const int fd = ::open(err_path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd >= 0) ::dup2(fd, 2);
  }
  ::execv(argv[0], argv);
  const char msg[] = "pneuma: cannot exec the child process\n";
  (void)!::write(2, msg, sizeof msg - 1);
  ::_exit(127);
}

}  // namespace

std::string DescribeWaitStatus(int status) {
  if (WIFEXITED(status)) return fmt::format("exit {}", WEXITSTATUS(status));
  if (WIFSIGNALED(status))
    return fmt::format("killed by signal {} ({})", WTERMSIG(status), ::strsignal(WTERMSIG(status)));
  return fmt::format("wait status {}", status);
}

ChildProcess::ChildProcess(const std::vector<std::string>& argv, const ChildOptions& options) {
  if (argv.empty()) throw std::invalid_argument("ChildProcess: empty argv");
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const char* err_path = options.stderr_path.empty() ? nullptr : options.stderr_path.c_str();
  const pid_t parent = ::getpid();
  pid_ = ::fork();
  if (pid_ < 0) throw std::runtime_error(fmt::format("{}: cannot start: fork: {}", argv[0], std::strerror(errno)));
  if (pid_ == 0) ExecChild(args.data(), options, err_path, parent);
  ::setpgid(pid_, pid_);  // also here: no window where a signal to the group misses it
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0) Terminate();
}

int ChildProcess::Wait() {
  if (pid_ <= 0) return 0;
  struct sigaction fwd {}, old_int {}, old_term {};
  fwd.sa_handler = ForwardSignal;
  sigemptyset(&fwd.sa_mask);
  g_forwarded = 0;
  g_forward_group = pid_;
  ::sigaction(SIGINT, &fwd, &old_int);
  ::sigaction(SIGTERM, &fwd, &old_term);
  int status = 0;
  while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  g_forward_group = 0;
  pid_ = -1;
  ::sigaction(SIGINT, &old_int, nullptr);
  ::sigaction(SIGTERM, &old_term, nullptr);
  if (const int sig = g_forwarded.exchange(0); sig != 0) ::raise(sig);
  return status;
}

void ChildProcess::Terminate() {
  if (pid_ <= 0) return;
  ::kill(-pid_, SIGTERM);
  ::kill(pid_, SIGTERM);
  int status = 0;
  for (int i = 0; i < 200; ++i) {  // up to 2 s for a clean exit
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_ || (r < 0 && errno != EINTR)) {
      pid_ = -1;
      return;
    }
    ::usleep(10000);
  }
  ::kill(-pid_, SIGKILL);
  ::kill(pid_, SIGKILL);
  while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  pid_ = -1;
}

}  // namespace pneuma
