#include "pneuma/runners/studies/machine_info.h"

#include <array>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <thread>

#ifndef PNEUMA_SOURCE_DIR
#define PNEUMA_SOURCE_DIR "."
#endif

namespace pneuma {
namespace {

std::string Run(const std::string& cmd) {
  std::string out;
  if (FILE* f = ::popen(cmd.c_str(), "r")) {
    std::array<char, 256> buf;
    while (std::fgets(buf.data(), buf.size(), f)) out += buf.data();
    ::pclose(f);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

}  // namespace

nlohmann::json MachineInfo() {
  std::string cpu = "unknown";
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  }
  return {{"cpu", cpu}, {"cores", std::thread::hardware_concurrency()}};
}

std::string GitRevision() {
  static const std::string rev = [] {
    const std::string dir = PNEUMA_SOURCE_DIR;
    std::string r = Run("git -C '" + dir + "' rev-parse --short HEAD 2>/dev/null");
    if (r.empty()) return std::string("unknown");
    if (!Run("git -C '" + dir + "' status --porcelain --untracked-files=no 2>/dev/null").empty()) r += "-dirty";
    return r;
  }();
  return rev;
}

std::string UtcNow() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace pneuma
