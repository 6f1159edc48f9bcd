#pragma once
// The rule a study ranks its candidates by; parsed where study files are read
// (study.cc), so it lives apart from the winner file's code (winner.cc).
#include <string>

namespace pneuma {

/// Open loop: `best-cost` (lowest J), `realtime:MS` (lowest J whose median
/// solve time fits MS). Closed loop: `tracking` (lowest RMSE among runs with no
/// deadline miss and every command in bounds), `tracking-within:MS` (lowest
/// RMSE whose compute p99 fits MS, commands in bounds).
struct RankRule {
  enum class Kind { kBestCost, kRealtime, kTracking, kTrackingWithin };
  Kind kind = Kind::kBestCost;
  double budget_ms = 0;
  std::string text = "best-cost";
  bool closed_loop() const { return kind == Kind::kTracking || kind == Kind::kTrackingWithin; }
  /// Throws std::invalid_argument naming the valid rules.
  static RankRule Parse(const std::string& text);
};

}  // namespace pneuma
