#include "pneuma/runners/studies/report_runner.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include "pneuma/common/staged_folder.h"
#include "pneuma/common/child_process.h"
#include "pneuma/common/input_file.h"
#include "pneuma/common/output_file.h"
#include "pneuma/common/output_guard.h"

#ifndef PNEUMA_SOURCE_DIR
#define PNEUMA_SOURCE_DIR "."
#endif

namespace pneuma {
namespace fs = std::filesystem;
namespace {

std::string ScriptPath() {
  if (const char* env = std::getenv("PNEUMA_REPORTS_DIR")) return std::string(env) + "/make_report.py";
  const std::string source = std::string(PNEUMA_SOURCE_DIR) + "/reports/make_report.py";
  if (fs::exists(source)) return source;
  return std::string(PNEUMA_INSTALL_DATADIR) + "/reports/make_report.py";
}

// The last non-empty line of the script's stderr: Python's traceback ends with
// the exception ("OSError: [Errno 28] No space left on device: ...").
std::string LastLine(const std::string& text) {
  std::size_t end = text.find_last_not_of("\n\r ");
  if (end == std::string::npos) return {};
  const std::size_t start = text.rfind('\n', end);
  return text.substr(start == std::string::npos ? 0 : start + 1, end - (start == std::string::npos ? 0 : start + 1) + 1);
}

struct TempStderr {
  std::string path;
  TempStderr() {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/pneuma-report-err-XXXXXX";
    const int fd = ::mkstemp(pattern.data());
    if (fd >= 0) {
      ::close(fd);
      path = pattern;
    }
  }
  ~TempStderr() {
    if (!path.empty()) ::unlink(path.c_str());
  }
  std::string Read() const {
    try {
      return path.empty() ? std::string() : ReadInputFile(path, 1 << 20, "report script's stderr");
    } catch (const std::exception&) {
      return {};
    }
  }
};

}  // namespace

std::string MakeReport(const std::vector<std::string>& results, const std::string& dir_arg, const std::string& pareto,
                       bool force) {
  std::string out_dir = dir_arg;
  while (out_dir.size() > 1 && out_dir.back() == '/') out_dir.pop_back();
  const std::string script = ScriptPath();
  if (!fs::exists(script))
    throw std::runtime_error(fmt::format("report script not found at {} (set PNEUMA_REPORTS_DIR)", script));
  // Built in a staging folder and moved into place: a failed report leaves
  // nothing behind (common/staged_folder.h).
  StagedFolder staged(out_dir, ReportFileNames(), force);
  const std::string& tmp = staged.path();
  std::vector<std::string> argv = {"/usr/bin/python3", script};
  for (const auto& r : results) argv.push_back(r);
  argv.push_back("--out");
  argv.push_back(tmp);
  if (!pareto.empty()) {
    argv.push_back("--pareto");
    argv.push_back(pareto);
  }
  TempStderr err;
  ChildProcess child(argv, ChildOptions{true, err.path});
  const int status = child.Wait();
  const std::string messages = err.Read();
  if (status != 0) {
    const std::string last = LastLine(messages);
    throw std::runtime_error(fmt::format("report into {} failed ({}){}{}; nothing was written", out_dir,
                                         DescribeWaitStatus(status), last.empty() ? "" : ": ", last));
  }
  if (!messages.empty()) std::fputs(messages.c_str(), stderr);  // the script's warnings
  staged.Commit();
  return (fs::path(out_dir) / "index.html").string();
}

}  // namespace pneuma
