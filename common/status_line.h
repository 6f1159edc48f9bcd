#pragma once
// Long real-time runs (mpc, rig, excite) say how far they are: a status line
// on stderr every few seconds when stderr is a terminal, nothing in a log or
// a pipe (those get the summary at the end). The caller formats the line
// itself (fmt::print to stderr, no allocation) when Due says so.
#include <unistd.h>

#include <cstdint>

namespace pneuma {

class StatusLine {
 public:
  static constexpr double kDefaultPeriodS = 2.0;

  explicit StatusLine(bool enabled = true, double period_s = kDefaultPeriodS)
      : enabled_(enabled && ::isatty(2) == 1), period_ns_(static_cast<std::int64_t>(period_s * 1e9)) {}

  /// True, once per period, when a line should be printed at now_ns (the
  /// first period starts at the first call).
  bool Due(std::int64_t now_ns) {
    if (!enabled_) return false;
    if (next_ns_ == 0) next_ns_ = now_ns + period_ns_;
    if (now_ns < next_ns_) return false;
    next_ns_ = now_ns + period_ns_;
    return true;
  }

  bool enabled() const { return enabled_; }

 private:
  bool enabled_;
  std::int64_t period_ns_;
  std::int64_t next_ns_ = 0;
};

}  // namespace pneuma
