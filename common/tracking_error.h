#pragma once
// Tracking-error statistics of a closed loop (RMSE and max |error|), shared
// by the simulated closed loop and the UDP loop for pressures and angles.
// Non-finite errors (no reference, bad data) are skipped.
#include <algorithm>
#include <cmath>

namespace pneuma {

struct TrackingError {
  double sum_sq = 0, max_abs = 0;
  long count = 0;
  void Add(double e) {
    if (!std::isfinite(e)) return;
    sum_sq += e * e;
    max_abs = std::max(max_abs, std::abs(e));
    ++count;
  }
  double Rmse() const { return count ? std::sqrt(sum_sq / count) : 0.0; }
};

}  // namespace pneuma
