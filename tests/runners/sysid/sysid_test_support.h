#pragma once
// Shared by the sysid tests: the "true" plant (valve constants away from the
// defaults), seeded logs of the three experiments, a temporary directory and
// the CLI run as a child.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "pneuma/runners/sysid/excitation.h"
#include "pneuma/runners/sysid/log_csv.h"
#include "pneuma/runners/sysid/plant_sim.h"

namespace pneuma::sysid::test_support {

/// The plant the tests identify: a_max +20 %, k -15 %, u0 +0.05 V from the
/// spec defaults; b = 1, a_leak = 1e-10 m^2 as the fit assumes; 5 cm^3 sealed.
inline ValveParams TrueValve() {
  ValveParams v;
  v.a_max = 9.6e-7;
  v.k = 2.125;
  v.u0 = 0.45;
  return v;
}

/// 200 Hz logs, 0.5 kPa Gaussian noise on p, the supply drifting by +-10 kPa.
inline PlantSimSettings TruePlant(std::uint64_t seed) {
  PlantSimSettings s;
  s.plant.valve = TrueValve();
  s.rate_hz = 200.0;
  s.substeps = 50;
  s.noise_pa = 500.0;
  s.p_c_drift = 10e3;
  s.seed = seed;
  return s;
}

/// One log of the plan `kind` from the true plant (plan seed and noise seed from `seed`).
inline SysidLog SimulateExperiment(ExcitationKind kind, std::uint64_t seed, const std::string& source,
                                   ExcitationSettings plan = {}) {
  plan.kind = kind;
  plan.seed = seed;
  return SimulatePlantLog(TruePlant(1000 + seed), MakeExcitation(plan, 200.0), source);
}

/// What `pneuma ARGS` printed (stdout and stderr) and its exit code.
struct CmdResult {
  int code = -1;
  std::string output;
};

inline CmdResult RunPneuma(const std::string& args) {
  const std::string cmd = std::string(PNEUMA_BINARY_DIR) + "/pneuma " + args + " 2>&1";
  CmdResult r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// A fresh directory under the system temp dir, removed with the object.
class TempDir {
 public:
  explicit TempDir(const std::string& name) {
    path_ = std::filesystem::temp_directory_path() /
            ("pneuma_" + name + "_" + std::to_string(::getpid()) + "_" +
             std::to_string(reinterpret_cast<std::uintptr_t>(this)));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string File(const std::string& name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace pneuma::sysid::test_support
