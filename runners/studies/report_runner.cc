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

// Removes a folder tree, ignoring errors (cleanup after a failure).
void RemoveTree(const std::string& dir) {
  std::error_code ec;
  fs::remove_all(dir, ec);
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

// Moves the finished report from `tmp` into `out_dir`: index.html and
// report.md by the output rules (replaced only with force), figures replacing
// regular files of the same name (a report's own).
void MoveReport(const std::string& tmp, const std::string& out_dir, bool force) {
  const auto& mine = ReportFileNames();
  for (const auto& e : fs::directory_iterator(tmp)) {
    const std::string name = e.path().filename().string();
    const bool guarded = std::find(mine.begin(), mine.end(), name) != mine.end();
    MoveIntoPlace(e.path().string(), (fs::path(out_dir) / name).string(), guarded ? force : true);
  }
}

}  // namespace

std::string MakeReport(const std::vector<std::string>& results, const std::string& dir_arg, const std::string& pareto,
                       bool force) {
  std::string out_dir = dir_arg;
  while (out_dir.size() > 1 && out_dir.back() == '/') out_dir.pop_back();
  const std::string script = ScriptPath();
  if (!fs::exists(script))
    throw std::runtime_error(fmt::format("report script not found at {} (set PNEUMA_REPORTS_DIR)", script));
  // Built in a temporary folder beside or inside out_dir (same file system),
  // then moved into place: a failed report leaves nothing behind.
  std::error_code ec;
  if (const fs::path parent = fs::path(out_dir).parent_path(); !parent.empty()) fs::create_directories(parent, ec);
  const bool existed = fs::is_directory(out_dir, ec);
  const std::string tmp = existed ? (fs::path(out_dir) / fmt::format(".report.tmp-{}", ::getpid())).string()
                                  : TempNameBeside(out_dir);
  RemoveTree(tmp);
  if (!fs::create_directory(tmp, ec))
    throw std::runtime_error(fmt::format("{}: cannot create the report folder: {}", out_dir, ec.message()));
  std::vector<std::string> argv = {"/usr/bin/python3", script};
  for (const auto& r : results) argv.push_back(r);
  argv.push_back("--out");
  argv.push_back(tmp);
  if (!pareto.empty()) {
    argv.push_back("--pareto");
    argv.push_back(pareto);
  }
  TempStderr err;
  int status = 0;
  try {
    ChildProcess child(argv, ChildOptions{true, err.path});
    status = child.Wait();
  } catch (...) {
    RemoveTree(tmp);
    throw;
  }
  const std::string messages = err.Read();
  if (status != 0) {
    RemoveTree(tmp);
    const std::string last = LastLine(messages);
    throw std::runtime_error(fmt::format("report into {} failed ({}){}{}; nothing was written", out_dir,
                                         DescribeWaitStatus(status), last.empty() ? "" : ": ", last));
  }
  if (!messages.empty()) std::fputs(messages.c_str(), stderr);  // the script's warnings
  try {
    if (!existed) {
      if (::rename(tmp.c_str(), out_dir.c_str()) != 0)
        throw std::runtime_error(fmt::format("{}: cannot move the report into place: {}", out_dir, std::strerror(errno)));
    } else {
      MoveReport(tmp, out_dir, force);
      RemoveTree(tmp);
    }
  } catch (...) {
    RemoveTree(tmp);
    throw;
  }
  return (fs::path(out_dir) / "index.html").string();
}

}  // namespace pneuma
