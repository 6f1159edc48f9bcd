#include "pneuma/runners/studies/result_reader.h"

#include <fmt/format.h>

#include "pneuma/common/input_file.h"

#include <limits>

namespace pneuma {
namespace {

using nlohmann::json;

// Integer-valued JSON number within [lo, hi]. Floats are refused: a reader's
// get<int>() of 1e300 would be undefined behaviour, and writers never emit them.
bool IntegerIn(const json& j, std::int64_t lo, std::int64_t hi) {
  if (j.is_number_unsigned()) {
    const std::uint64_t v = j.get<std::uint64_t>();
    return (lo <= 0 || v >= static_cast<std::uint64_t>(lo)) && v <= static_cast<std::uint64_t>(hi);  // hi >= 0
  }
  if (j.is_number_integer()) {
    const std::int64_t v = j.get<std::int64_t>();
    return v >= lo && v <= hi;
  }
  return false;
}

// One line of a file: kept, or dropped with a warning naming file and line.
void TakeLine(const std::string& line, const std::string& origin, std::size_t number, ResultFile& f) {
  if (line.empty()) return;
  json j;
  if (!ParseResultLine(line, j)) {
    f.warnings.push_back(
        fmt::format("{}:{}: dropped an unreadable line ({} bytes; a torn write?)", origin, number, line.size()));
    return;
  }
  if (const std::string why = ExplainResultLine(j); !why.empty()) {
    f.warnings.push_back(fmt::format("{}:{}: dropped a result line: {}", origin, number, why));
    return;
  }
  f.lines.push_back(std::move(j));
}

}  // namespace

bool ParseResultLine(const std::string& text, nlohmann::json& out) {
  out = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  return out.is_object();
}

std::string ExplainResultLine(const nlohmann::json& j) {
  if (!j.is_object()) return "not a JSON object";
  for (const char* k : {"key", "problem", "solver", "status"})
    if (j.contains(k) && !j[k].is_string()) return fmt::format("'{}' is not a string", k);
  if (j.contains("cost") && !(j["cost"].is_number() || j["cost"].is_null())) return "'cost' is not a number or null";
  if (j.contains("iterations") && !IntegerIn(j["iterations"], 0, std::numeric_limits<int>::max()))
    return "'iterations' is not an integer in [0, 2^31 - 1]";
  if (j.contains("solve_time_s") && !j["solve_time_s"].is_number()) return "'solve_time_s' is not a number";
  if (j.contains("entry_index") && !IntegerIn(j["entry_index"], 0, kMaxStudyEntries - 1))
    return fmt::format("'entry_index' is not an integer in [0, {})", kMaxStudyEntries);
  if (j.contains("study")) {
    const json& s = j["study"];
    if (!s.is_object()) return "'study' is not an object";
    if (s.contains("hash") && !s["hash"].is_string()) return "'study.hash' is not a string";
    if (s.contains("n_entries") && !IntegerIn(s["n_entries"], 0, kMaxStudyEntries))
      return fmt::format("'study.n_entries' is not an integer in [0, {}]", kMaxStudyEntries);
  }
  return {};
}

ResultFile ParseResultText(const std::string& text, const std::string& origin) {
  ResultFile f;
  std::size_t number = 0;
  for (std::size_t pos = 0; pos < text.size();) {
    const std::size_t nl = text.find('\n', pos);
    const std::size_t end = nl == std::string::npos ? text.size() : nl;
    TakeLine(text.substr(pos, end - pos), origin, ++number, f);
    pos = end + 1;
  }
  return f;
}

ResultFile ReadResultFile(const std::string& path) {
  const auto text = ReadInputFileIfExists(path, kMaxResultFileBytes, "results file");
  if (!text) return {};
  return ParseResultText(*text, path);
}

std::string ExplainNotResumable(const std::string& text, const std::string& origin) {
  std::size_t number = 0;
  for (std::size_t pos = 0; pos < text.size();) {
    const std::size_t nl = text.find('\n', pos);
    ++number;
    if (nl == std::string::npos) {
      // A torn last write starts like every line a writer emits.
      if (text[pos] == '{') return {};
      return fmt::format("{}:{}: the unterminated last line is not the start of a Pneuma result line", origin,
                         number);
    }
    const std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    if (line.empty()) continue;
    json j;
    if (!ParseResultLine(line, j))
      return fmt::format("{}:{}: not a JSON object, so not a Pneuma result line", origin, number);
    if (const std::string why = ExplainResultLine(j); !why.empty())
      return fmt::format("{}:{}: not a Pneuma result line: {}", origin, number, why);
    for (const char* k : {"solver", "problem", "status"})
      if (!j.contains(k)) return fmt::format("{}:{}: not a Pneuma result line: no '{}'", origin, number, k);
  }
  return {};
}

}  // namespace pneuma
