#pragma once
// Tests that run `pneuma` commands as processes (two ends of a UDP link):
// spawning with stderr to a file, waiting, reading what they said.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace pneuma_test {

/// The CLI built beside the tests.
inline const std::string kPneuma = std::string(PNEUMA_BINARY_DIR) + "/pneuma";

/// fork + exec of args; stderr to stderr_path, stdout to /dev/null.
inline pid_t Spawn(const std::vector<std::string>& args, const std::string& stderr_path) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    std::freopen(stderr_path.c_str(), "w", stderr);
    std::freopen("/dev/null", "w", stdout);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

/// The exit code (128 + signal when killed).
inline int Wait(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Waits (at most 60 s) for `what` in the file a process writes its stderr
/// to; false when it exited first or the time ran out.
inline bool Said(pid_t pid, const std::string& err_path, const std::string& what) {
  for (int i = 0; i < 6000; ++i) {
    if (ReadText(err_path).find(what) != std::string::npos) return true;
    if (waitpid(pid, nullptr, WNOHANG) == pid) return false;
    usleep(10000);
  }
  return false;
}

/// A port below the kernel's ephemeral range (32768+), where other tests'
/// port-0 sockets land; offset tells a test's ports apart.
inline int Port(int offset) { return 20000 + (getpid() * 7 + offset) % 12000; }

/// A fresh folder /tmp/PREFIX_XXXXXX.
inline std::string MakeTempDir(const std::string& prefix) {
  std::string tmpl = "/tmp/" + prefix + "_XXXXXX";
  return mkdtemp(tmpl.data());
}

}  // namespace pneuma_test
