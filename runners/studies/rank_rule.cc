#include "pneuma/runners/studies/rank_rule.h"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>
#include <utility>

namespace pneuma {

RankRule RankRule::Parse(const std::string& text) {
  RankRule r;
  r.text = text;
  if (text == "best-cost") return r;
  if (text == "tracking") {
    r.kind = Kind::kTracking;
    return r;
  }
  for (const auto& [prefix, kind] : {std::make_pair(std::string("realtime:"), Kind::kRealtime),
                                     std::make_pair(std::string("tracking-within:"), Kind::kTrackingWithin)}) {
    if (text.rfind(prefix, 0) != 0) continue;
    try {
      size_t used = 0;
      r.budget_ms = std::stod(text.substr(prefix.size()), &used);
      if (used == text.size() - prefix.size() && r.budget_ms > 0 && std::isfinite(r.budget_ms)) {
        r.kind = kind;
        return r;
      }
    } catch (const std::exception&) {
    }
  }
  throw std::invalid_argument(fmt::format(
      "rule: expected best-cost, realtime:BUDGET_MS, tracking or tracking-within:BUDGET_MS (budget > 0), got '{}'",
      text));
}

}  // namespace pneuma
