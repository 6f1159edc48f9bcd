#pragma once
// Clocks and summaries for `pneuma bench` and the Google Benchmark binaries.
// Every figure records wall time (what a user waits) and the thread's CPU
// time (what one core spends: robust to other load on a shared machine).
#include <nlohmann/json.hpp>
#include <vector>

namespace pneuma::bench {

double WallSeconds();
double ThreadCpuSeconds();

/// One timed call: both clocks.
struct Sample {
  double wall_s = 0, cpu_s = 0;
};

struct Stats {
  int n = 0;
  double median_s = 0, min_s = 0, p90_s = 0, max_s = 0;
};

Stats Summarize(std::vector<double> seconds);
/// {"median_ms", "min_ms", "p90_ms", "max_ms", "n"} of the wall and CPU clocks.
nlohmann::json TimingJson(const std::vector<Sample>& samples);
Stats WallStats(const std::vector<Sample>& samples);
Stats CpuStats(const std::vector<Sample>& samples);

/// Calls f until at least min_reps calls and min_time_s of wall time; one sample per call.
template <class F>
std::vector<Sample> Repeat(F&& f, int min_reps, double min_time_s) {
  std::vector<Sample> out;
  const double start = WallSeconds();
  while (static_cast<int>(out.size()) < min_reps || WallSeconds() - start < min_time_s) {
    const double w0 = WallSeconds(), c0 = ThreadCpuSeconds();
    f();
    out.push_back({WallSeconds() - w0, ThreadCpuSeconds() - c0});
    if (out.size() > 100000) break;
  }
  return out;
}

/// Least-squares slope of log(y) against log(x): the scaling exponent.
double LogLogSlope(const std::vector<double>& x, const std::vector<double>& y);

/// The 1-minute load average (machine context for the figures).
double LoadAverage1();

}  // namespace pneuma::bench
