#pragma once
// Timing figures shared by the rig and the fault relay: a fixed-size latency
// histogram (sized once: Add never allocates, so it can sit in a real-time
// loop) whose quantiles follow common/quantile.h.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "pneuma/common/clock.h"
#include "pneuma/common/quantile.h"

namespace pneuma {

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
  /// Upper edge of the bin holding the sample of QuantileRank(q) (0 when
  /// empty), capped at max: the nearest-rank quantile to 1 us.
  double Quantile(double q) const {
    if (count_ == 0) return 0.0;
    const std::uint64_t rank = QuantileRank(q, static_cast<std::size_t>(count_));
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
