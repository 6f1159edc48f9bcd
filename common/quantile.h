#pragma once
// The one quantile definition behind every p50 / p99 Pneuma prints (mpc's
// reply latency and policy lag, closed-loop compute times in sweeps and
// experiments, the rig's jitter and plant step, the relay's reply latency).
//
// Nearest rank (Hyndman & Fan type 1, the inverse of the empirical CDF): the
// q-quantile of n samples is the sample of rank ceil(q n) in ascending order
// (rank 1 for q = 0). It is always one of the measured values, never an
// interpolation between two, so "p99 = 120 us" means a tick took 120 us, and
// a fixed-bin histogram gives the same rank (LatencyHistogram::Quantile).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace pneuma {

/// The 1-based rank of the q-quantile among n >= 1 samples, in [1, n].
inline std::size_t QuantileRank(double q, std::size_t n) {
  if (!(q > 0)) return 1;
  if (q >= 1) return n;
  // q n is computed in double: 0.99 * 100 is 99 (not 99.000...01), so the
  // ceiling is the textbook rank for the quantiles printed (0.5, 0.9, 0.99).
  const double r = std::ceil(q * static_cast<double>(n));
  return std::clamp<std::size_t>(static_cast<std::size_t>(r), 1, n);
}

/// The q-quantile of v (0 when empty). Reorders v (nth_element, no full sort).
inline double QuantileInPlace(std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::ptrdiff_t>(QuantileRank(q, v.size()) - 1);
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<std::size_t>(k)];
}

/// The same on a copy, leaving the samples in order.
inline double Quantile(std::vector<double> v, double q) { return QuantileInPlace(v, q); }

}  // namespace pneuma
