#pragma once
// Tracking-error statistics of a closed loop (RMSE and max |error|), shared
// by the simulated closed loop and the UDP loop for pressures and angles.
// Non-finite errors (no reference, bad data) are skipped.
#include <algorithm>
#include <cmath>
#include <vector>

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

/// The mean and the worst of per-actuator (or per-joint) figures, as the
/// summaries print them; both 0 when there are none.
struct MeanAndWorst {
  double mean = 0, worst = 0;
};
inline MeanAndWorst OverChannels(const std::vector<double>& per_channel) {
  MeanAndWorst m;
  if (per_channel.empty()) return m;
  for (double e : per_channel) {
    m.mean += e;
    m.worst = std::max(m.worst, e);
  }
  m.mean /= static_cast<double>(per_channel.size());
  return m;
}
inline MeanAndWorst OverChannels(const std::vector<TrackingError>& errors) {
  std::vector<double> rmse;  // off the hot path: status lines and summaries
  rmse.reserve(errors.size());
  for (const TrackingError& e : errors) rmse.push_back(e.Rmse());
  return OverChannels(rmse);
}

}  // namespace pneuma
