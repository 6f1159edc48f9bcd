#include "pneuma/runners/adapt/adapt_log.h"

#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <istream>
#include <sstream>
#include <stdexcept>

#include "pneuma/common/input_file.h"
#include "pneuma/common/output_file.h"

namespace pneuma {
namespace {

constexpr const char* kHeader =
    "t_s,actuator,outcome,c2,c3,c4,c5,c6,c7,c8,c9,cg,heldout_before_kpa,heldout_after_kpa,tracking_before_kpa,"
    "tracking_after_kpa,condition,condition_regularized,train_rows,heldout_rows,refit_ms,reason";
constexpr int kColumns = 22;
constexpr std::uint64_t kMaxLogBytes = 256ull << 20;

std::string Num(double v) { return std::isfinite(v) ? fmt::format("{}", v) : "nan"; }

std::string Quoted(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) out += ch == '"' ? '\'' : (ch == '\n' ? ' ' : ch);
  return out + "\"";
}

// The first kColumns - 1 fields split at commas; the rest (the quoted reason) as one.
std::vector<std::string> SplitRow(const std::string& line) {
  std::vector<std::string> f;
  std::size_t at = 0;
  while (static_cast<int>(f.size()) < kColumns - 1) {
    const std::size_t comma = line.find(',', at);
    if (comma == std::string::npos) break;
    f.push_back(line.substr(at, comma - at));
    at = comma + 1;
  }
  f.push_back(line.substr(at));
  return f;
}

// The writer ends every row with its newline in the same write, so a last
// line without one was cut short (a full disk, a copy of a file still being
// written). Its fields may still parse, as other numbers than were meant:
// refused, not guessed at.
void RefuseCutShort(const std::istream& in, const std::string& path, int line) {
  if (in.eof())
    throw std::invalid_argument(fmt::format(
        "{}: line {}: the last line has no newline: a row cut short while it was written; refused (delete that "
        "line to use the rows before it)",
        path, line));
}

// Checked before the partial file is created: an existing log is refused
// before the run starts, not at its end.
const std::string& CheckedOutput(const std::string& path, bool force) {
  CheckOutputPath(path, force);
  return path;
}

}  // namespace

std::string AdaptLogHeaderLine() { return std::string(kHeader) + "\n"; }

std::string AdaptLogRow(const AdaptCandidate& c) {
  const ParametricParams& p = c.params;
  return fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", c.t, c.actuator,
                     AdaptOutcomeName(c.outcome), p.c2, p.c3, p.c4, p.c5, p.c6, p.c7, p.c8, p.c9, p.cg,
                     Num(c.heldout_before_kpa), Num(c.heldout_after_kpa), Num(c.tracking_before_kpa),
                     Num(c.tracking_after_kpa), Num(c.condition), Num(c.condition_regularized), c.train_rows,
                     c.heldout_rows, Num(c.refit_ms), Quoted(c.reason));
}

std::string AdaptLogCsv(const std::vector<AdaptCandidate>& rows) {
  std::string out = AdaptLogHeaderLine();
  for (const AdaptCandidate& c : rows) out += AdaptLogRow(c);
  return out;
}


AdaptLogWriter::AdaptLogWriter(const std::string& path, bool force)
    : file_(CheckedOutput(path, force), force, WhileWriting::kTailable) {
  const std::string header = AdaptLogHeaderLine();
  if (!file_.TryWrite(header.data(), header.size()) || !file_.Flush())
    throw std::runtime_error(fmt::format("{}: cannot write the adapt log header: {}", PartialName(path),
                                         std::strerror(errno)));
}

void AdaptLogWriter::Append(const AdaptCandidate& c) {
  line_ = AdaptLogRow(c);
  // Into an empty buffer, then one write(2) of the row: a SIGKILL leaves it whole or absent. A short
  // write (a full disk) can leave part of it; the reader refuses such a last line, and Commit this log.
  if (file_.TryWrite(line_.data(), line_.size()) && file_.Flush()) {
    ++rows_;
    return;
  }
  if (!warned_)
    fmt::print(stderr, "adapt: {}: write failed: {}; the adapt log will be refused at the end\n",
               PartialName(file_.path()), std::strerror(errno));
  warned_ = true;
}

void AdaptLogWriter::Commit() { file_.Commit(); }

AdaptedFromLog ReadAdaptedConstants(const std::string& path, int actuator) {
  const std::string text = ReadInputFile(path, kMaxLogBytes, "adapt log");
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line) || line != kHeader)
    throw std::invalid_argument(fmt::format("{}: line 1: expected the adapt log header '{}'", path, kHeader));
  RefuseCutShort(in, path, 1);
  AdaptedFromLog out;
  bool found = false;
  int n = 1;
  while (std::getline(in, line)) {
    ++n;
    RefuseCutShort(in, path, n);
    if (line.empty()) continue;
    const std::vector<std::string> f = SplitRow(line);
    if (static_cast<int>(f.size()) != kColumns)
      throw std::invalid_argument(fmt::format("{}: line {}: expected {} fields, got {}", path, n, kColumns, f.size()));
    std::array<double, 12> v{};
    for (int i : {0, 1, 3, 4, 5, 6, 7, 8, 9, 10, 11}) {
      std::size_t used = 0;
      try {
        v[static_cast<std::size_t>(i)] = std::stod(f[static_cast<std::size_t>(i)], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != f[static_cast<std::size_t>(i)].size() || !std::isfinite(v[static_cast<std::size_t>(i)]))
        throw std::invalid_argument(fmt::format("{}: line {}, column {}: expected a finite number, got '{}'", path, n,
                                                i + 1, f[static_cast<std::size_t>(i)]));
    }
    const std::string& outcome = f[2];
    if (outcome != "accepted" && outcome != "rejected" && outcome != "reverted" && outcome != "kept")
      throw std::invalid_argument(fmt::format(
          "{}: line {}, column 3: expected accepted, rejected, reverted or kept, got '{}'", path, n, outcome));
    if (static_cast<int>(v[1]) != actuator || outcome == "rejected" || outcome == "kept") continue;
    found = true;
    out.t = v[0];
    out.params = {v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10], v[11]};
    (outcome == "accepted" ? out.swaps : out.reverts) += 1;
  }
  if (!found)
    throw std::invalid_argument(fmt::format(
        "{}: actuator {} has no accepted or reverted row: its constants never changed from the problem's", path,
        actuator));
  return out;
}

}  // namespace pneuma
