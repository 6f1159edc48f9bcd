#include "pneuma/common/output_guard.h"

#include <fmt/format.h>

#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace pneuma {

void GuardOutputFile(const std::string& path, bool force) {
  if (force || path.empty()) return;
  std::error_code ec;
  // symlink_status: a dangling link is still something we would write through.
  if (std::filesystem::exists(std::filesystem::symlink_status(path, ec)))
    throw std::invalid_argument(fmt::format("{} exists; not overwriting it (pass --force to replace it)", path));
}

void GuardOutputFiles(const std::vector<std::string>& paths, bool force) {
  for (const auto& p : paths) GuardOutputFile(p, force);
}

void GuardOutputDir(const std::string& dir, const std::vector<std::string>& names, bool force) {
  if (force || dir.empty()) return;
  for (const auto& n : names) {
    const std::string path = (std::filesystem::path(dir) / n).string();
    std::error_code ec;
    if (std::filesystem::exists(std::filesystem::symlink_status(path, ec)))
      throw std::invalid_argument(
          fmt::format("{} exists (output directory {}); not overwriting it (pass --force to replace it)", path, dir));
  }
}

const std::vector<std::string>& ReportFileNames() {
  static const std::vector<std::string> names = {"index.html", "report.md"};
  return names;
}

}  // namespace pneuma
