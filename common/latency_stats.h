#pragma once
// Timing figures shared by the rig and the fault relay: the monotonic clock
// both stamp with, and a fixed-size latency histogram (sized once: Add never
// allocates, so it can sit in a real-time loop).
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace pneuma {

/// CLOCK_MONOTONIC in ns (the clock of the wire protocol's t_ns).
inline std::int64_t MonoNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

/// Latencies in 1 us bins up to 100 ms (one overflow bin), exact max.
class LatencyHistogram {
 public:
  static constexpr int kBins = 100000;
  LatencyHistogram() : bins_(kBins + 1, 0) {}
  void Add(double us) {
    if (!(us >= 0)) us = 0;
    max_ = std::max(max_, us);
    ++bins_[us >= kBins ? kBins : static_cast<int>(us)];
    ++count_;
  }
  /// Upper edge of the bin holding quantile q (0 when empty), capped at max.
  double Quantile(double q) const {
    if (count_ == 0) return 0.0;
    const auto rank = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_))));
    std::uint64_t seen = 0;
    for (int b = 0; b <= kBins; ++b) {
      seen += bins_[b];
      if (seen >= rank) return std::min(max_, static_cast<double>(b + 1));
    }
    return max_;
  }
  double max() const { return max_; }

 private:
  std::vector<std::uint32_t> bins_;
  std::uint64_t count_ = 0;
  double max_ = 0.0;
};

}  // namespace pneuma
