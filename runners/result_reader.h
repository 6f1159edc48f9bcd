#pragma once
// Reads .jsonl result files. A run killed mid-write leaves at worst one torn
// last line: the reader drops it and says so, and loads everything else.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace pneuma {

struct ResultFile {
  std::vector<nlohmann::json> lines;
  std::vector<std::string> warnings;  ///< "FILE:LINE: dropped ..." for unreadable lines
};

/// Missing file -> empty result (nothing done yet). Unparsable lines are
/// dropped with a warning; a line that is not a JSON object too.
ResultFile ReadResultFile(const std::string& path);

/// Parses one line; false when it is not a JSON object.
bool ParseResultLine(const std::string& text, nlohmann::json& out);

}  // namespace pneuma
