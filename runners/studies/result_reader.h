#pragma once
// Reads .jsonl result files. A run killed mid-write leaves at worst one torn
// last line: the reader drops it and says so, and loads everything else.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace pneuma {

/// A study's entry count above this is not a study but a corrupt line: the
/// readers enumerate entry indices (merge lists the missing ones).
inline constexpr std::int64_t kMaxStudyEntries = 10000000;

struct ResultFile {
  std::vector<nlohmann::json> lines;
  std::vector<std::string> warnings;  ///< "FILE:LINE: dropped ..." for unreadable lines
};

/// Missing file -> empty result (nothing done yet). Anything but a regular
/// file, or one above kMaxResultFileBytes (common/input_file.h), throws. Unparsable lines are
/// dropped with a warning; so is a line that is not a JSON object, or one
/// whose fields the readers use have the wrong type (ExplainResultLine).
ResultFile ReadResultFile(const std::string& path);
/// Why `text` (a file's contents) must not be resumed into, or "" when it
/// may: every complete line must be a result line (a JSON object with solver,
/// problem and status that ExplainResultLine accepts) or empty; an
/// unterminated last line must at least start like one (a torn write).
std::string ExplainNotResumable(const std::string& text, const std::string& origin);
/// The same from the text of a file; `origin` names it in the warnings.
ResultFile ParseResultText(const std::string& text, const std::string& origin);

/// Parses one line; false when it is not a JSON object.
bool ParseResultLine(const std::string& text, nlohmann::json& out);

/// Why a result object cannot be used by the code that reads result files
/// (resume, the compare table, merge), or "" when it can. The fields they
/// read must have these types when present: key, problem, solver, status
/// strings; cost a number or null; iterations an integer in [0, 2^31 - 1];
/// solve_time_s a number; entry_index an integer in [0, kMaxStudyEntries);
/// study an object whose hash is a string and whose n_entries is an integer
/// in [0, kMaxStudyEntries].
std::string ExplainResultLine(const nlohmann::json& line);

}  // namespace pneuma
