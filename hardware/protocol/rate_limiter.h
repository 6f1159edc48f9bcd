#pragma once
// At most one event per interval, on a caller-supplied clock: the FAULT rate
// limits of both ends (docs/wire-protocol.md, Validity; README "Security of the
// control link"). Pure and allocation-free so the reply path can use it.
#include <cstdint>

namespace pneuma {

/// Default minimum gap between two FAULTs of one kind [ns]: one per second.
inline constexpr std::int64_t kDefaultFaultIntervalNs = 1000000000;

class RateLimiter {
 public:
  explicit RateLimiter(std::int64_t interval_ns = kDefaultFaultIntervalNs) : interval_ns_(interval_ns) {}

  /// True (and the event is counted as allowed) when no event was allowed in
  /// the last interval; else counted as suppressed. A clock that stepped
  /// backwards re-arms the limit rather than silencing events until it
  /// catches up.
  bool Allow(std::int64_t now_ns) {
    const std::int64_t elapsed = now_ns - last_ns_;
    if (any_ && elapsed >= 0 && elapsed < interval_ns_) {
      ++suppressed_;
      return false;
    }
    any_ = true;
    last_ns_ = now_ns;
    ++allowed_;
    return true;
  }
  /// Would Allow(now_ns) succeed? Changes nothing.
  bool Ready(std::int64_t now_ns) const {
    const std::int64_t elapsed = now_ns - last_ns_;
    return !any_ || elapsed < 0 || elapsed >= interval_ns_;
  }

  std::int64_t interval_ns() const { return interval_ns_; }
  std::uint64_t allowed() const { return allowed_; }
  std::uint64_t suppressed() const { return suppressed_; }

 private:
  std::int64_t interval_ns_;
  bool any_ = false;
  std::int64_t last_ns_ = 0;
  std::uint64_t allowed_ = 0;
  std::uint64_t suppressed_ = 0;
};

}  // namespace pneuma
