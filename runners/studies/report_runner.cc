#include "pneuma/runners/studies/report_runner.h"

#include <fmt/format.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#ifndef PNEUMA_SOURCE_DIR
#define PNEUMA_SOURCE_DIR "."
#endif

namespace pneuma {
namespace {

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string ScriptPath() {
  if (const char* env = std::getenv("PNEUMA_REPORTS_DIR")) return std::string(env) + "/make_report.py";
  const std::string source = std::string(PNEUMA_SOURCE_DIR) + "/reports/make_report.py";
  if (std::filesystem::exists(source)) return source;
  return std::string(PNEUMA_INSTALL_DATADIR) + "/reports/make_report.py";
}

}  // namespace

std::string MakeReport(const std::vector<std::string>& results, const std::string& out_dir, const std::string& pareto) {
  const std::string script = ScriptPath();
  if (!std::filesystem::exists(script))
    throw std::runtime_error(fmt::format("report script not found at {} (set PNEUMA_REPORTS_DIR)", script));
  std::string cmd = "/usr/bin/python3 " + Quote(script);
  for (const auto& r : results) cmd += " " + Quote(r);
  cmd += " --out " + Quote(out_dir);
  if (!pareto.empty()) cmd += " --pareto " + Quote(pareto);
  cmd += " >/dev/null";
  const int rc = std::system(cmd.c_str());
  if (rc != 0)
    throw std::runtime_error(fmt::format("report generation failed (exit {}): {}", WEXITSTATUS(rc), cmd));
  return (std::filesystem::path(out_dir) / "index.html").string();
}

}  // namespace pneuma
