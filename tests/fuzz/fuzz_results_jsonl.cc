// Result files (runners/result_reader.h): any text loads (never throws);
// every non-empty line is either kept or dropped with a warning. Every kept
// line must then survive the accesses the readers of result files make
// (resume in entry_runner.cc, the table in compare.cc, merge): an escaping
// nlohmann exception or undefined behaviour (a float cast to int) here is a
// line the reader should have dropped.
#include <cstddef>
#include <string>

#include "pneuma/runners/studies/result_reader.h"
#include "tests/fuzz/fuzz_targets.h"

namespace pneuma::fuzz {

int FuzzResultsJsonl(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const ResultFile f = ParseResultText(text, "fuzz.jsonl");
  std::size_t non_empty = 0;
  for (std::size_t pos = 0; pos < text.size();) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    non_empty += nl > pos;
    pos = nl + 1;
  }
  FuzzCheck(f.lines.size() + f.warnings.size() == non_empty, "every non-empty line is kept or warned about");
  for (const nlohmann::json& l : f.lines) {
    FuzzCheck(l.is_object() && ExplainResultLine(l).empty(), "kept lines are valid result objects");
    // The readers' accesses, as they are written there.
    if (l.contains("key")) (void)l["key"].get<std::string>();
    (void)l.value("problem", std::string("?"));
    (void)l.value("solver", std::string("?"));
    (void)l.value("status", std::string("error"));
    if (l.contains("cost") && l["cost"].is_number()) (void)l["cost"].get<double>();
    (void)l.value("iterations", 0);
    (void)l.value("settings", nlohmann::json::object());
    (void)l.value("solve_time_s", 0.0);
    (void)l.value("entry_index", -1);
    if (l.contains("study")) {
      (void)l["study"].value("hash", "");
      const std::size_t n_entries = l["study"].value("n_entries", std::size_t{0});
      FuzzCheck(n_entries <= static_cast<std::size_t>(kMaxStudyEntries), "n_entries within its cap");
    }
    (void)l.dump();
  }
  return 0;
}

}  // namespace pneuma::fuzz
