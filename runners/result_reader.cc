#include "runners/result_reader.h"

#include <fmt/format.h>

#include <fstream>

namespace pneuma {

bool ParseResultLine(const std::string& text, nlohmann::json& out) {
  out = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  return out.is_object();
}

ResultFile ReadResultFile(const std::string& path) {
  ResultFile f;
  std::ifstream in(path);
  if (!in) return f;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty()) continue;
    nlohmann::json j;
    if (ParseResultLine(line, j)) {
      f.lines.push_back(std::move(j));
    } else {
      f.warnings.push_back(fmt::format("{}:{}: dropped an unreadable line ({} bytes; a torn write?)", path, number,
                                       line.size()));
    }
  }
  return f;
}

}  // namespace pneuma
