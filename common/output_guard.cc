#include "pneuma/common/output_guard.h"

#include "pneuma/common/output_file.h"

#include <fmt/format.h>
#include <sys/stat.h>

#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace pneuma {

void GuardOutputFile(const std::string& path, bool force) { CheckOutputPath(path, force); }

void GuardOutputFiles(const std::vector<std::string>& paths, bool force) {
  for (const auto& p : paths) GuardOutputFile(p, force);
}

void GuardOutputDir(const std::string& dir, const std::vector<std::string>& names, bool force) {
  if (dir.empty()) return;
  struct stat st {};
  if (::stat(dir.c_str(), &st) == 0 && !S_ISDIR(st.st_mode))
    throw std::invalid_argument(fmt::format("{}: not a folder; cannot write the output files into it", dir));
  for (const auto& n : names) {
    const std::string path = (std::filesystem::path(dir) / n).string();
    if (::lstat(path.c_str(), &st) != 0) continue;
    if (!force)
      throw std::invalid_argument(
          fmt::format("{} exists (output directory {}); not overwriting it (pass --force to replace it)", path, dir));
    if (!S_ISREG(st.st_mode))
      throw std::invalid_argument(fmt::format("{} is not a regular file; --force replaces regular files only", path));
  }
}

const std::vector<std::string>& ReportFileNames() {
  static const std::vector<std::string> names = {"index.html", "report.md"};
  return names;
}

}  // namespace pneuma
