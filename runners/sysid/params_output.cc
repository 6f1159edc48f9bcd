#include "pneuma/runners/sysid/params_output.h"

#include <fmt/format.h>

#include <filesystem>
#include <stdexcept>

#include "pneuma/common/output_file.h"

namespace pneuma::sysid {
namespace {

std::string Comments(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) {
    // One comment line per line of text; never let a newline end the comment.
    std::size_t start = 0;
    while (true) {
      const std::size_t nl = l.find('\n', start);
      s += "# " + l.substr(start, nl == std::string::npos ? std::string::npos : nl - start) + "\n";
      if (nl == std::string::npos) break;
      start = nl + 1;
    }
  }
  return s;
}

/// Shortest round-trip decimal; problem files reject inf/nan, which a valid fit never has.
std::string Num(double v) { return fmt::format("{}", v); }

}  // namespace

std::string ParametricParamsYaml(const ParametricParams& p, const std::vector<std::string>& comments) {
  std::string y = Comments(comments);
  y += fmt::format("c2: {}\nc3: {}\nc4: {}\nc5: {}\nc6: {}\nc7: {}\nc8: {}\nc9: {}\ncg: {}\n", Num(p.c2), Num(p.c3),
                   Num(p.c4), Num(p.c5), Num(p.c6), Num(p.c7), Num(p.c8), Num(p.c9), Num(p.cg));
  return y;
}

std::string ThinPlateProblemYaml(const ThinPlateParams& t, double volume_cm3, double pc_kpa, double pr_kpa,
                                 const std::vector<std::string>& comments) {
  std::string y = Comments(comments);
  y += "problem: chamber-thinplate\n";
  y += "model:\n";
  y += "  kind: thinplate\n";
  y += fmt::format("  volume_cm3: {}\n", Num(volume_cm3));
  y += "  thinplate:\n";
  y += fmt::format("    a_seal: {}\n", Num(t.a_seal));
  y += fmt::format("    delta: {}\n", Num(t.delta));
  y += fmt::format("    valve: {{a_max: {}, a_leak: {}, b: {}, k: {}, u0: {}}}\n", Num(t.valve.a_max),
                   Num(t.valve.a_leak), Num(t.valve.b), Num(t.valve.k), Num(t.valve.u0));
  y += fmt::format("    gas: {{kappa: {}, R: {}, M: {}, T: {}, C: {}, Z: {}}}\n", Num(t.gas.kappa), Num(t.gas.R),
                   Num(t.gas.M), Num(t.gas.T), Num(t.gas.C), Num(t.gas.Z));
  y += fmt::format("supply: {{pc_kPa: {}, pr_kPa: {}}}\n", Num(pc_kpa), Num(pr_kpa));
  return y;
}

void WriteTextFile(const std::string& path, const std::string& text, bool force) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  std::error_code ec;
  if (p.has_parent_path()) fs::create_directories(p.parent_path(), ec);
  WriteFileAtomic(path, text, force);
}

}  // namespace pneuma::sysid
