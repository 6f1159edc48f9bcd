#include "pneuma/runners/bench/bench_timing.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <fstream>

#include "pneuma/common/clock.h"
#include "pneuma/common/quantile.h"

namespace pneuma::bench {

double WallSeconds() { return MonoSeconds(); }

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Stats Summarize(std::vector<double> s) {
  Stats st;
  st.n = static_cast<int>(s.size());
  if (s.empty()) return st;
  st.median_s = QuantileInPlace(s, 0.5);
  st.p90_s = QuantileInPlace(s, 0.9);
  st.min_s = *std::min_element(s.begin(), s.end());
  st.max_s = *std::max_element(s.begin(), s.end());
  return st;
}

Stats WallStats(const std::vector<Sample>& samples) {
  std::vector<double> v;
  for (const auto& s : samples) v.push_back(s.wall_s);
  return Summarize(v);
}

Stats CpuStats(const std::vector<Sample>& samples) {
  std::vector<double> v;
  for (const auto& s : samples) v.push_back(s.cpu_s);
  return Summarize(v);
}

namespace {
nlohmann::json StatsJson(const Stats& s) {
  return {{"median_ms", 1e3 * s.median_s}, {"min_ms", 1e3 * s.min_s}, {"p90_ms", 1e3 * s.p90_s},
          {"max_ms", 1e3 * s.max_s}, {"n", s.n}};
}
}  // namespace

nlohmann::json TimingJson(const std::vector<Sample>& samples) {
  return {{"wall", StatsJson(WallStats(samples))}, {"cpu", StatsJson(CpuStats(samples))}};
}

double LogLogSlope(const std::vector<double>& x, const std::vector<double>& y) {
  const size_t n = std::min(x.size(), y.size());
  if (n < 2) return std::nan("");
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = 0; i < n; ++i) {
    const double lx = std::log(x[i]), ly = std::log(y[i]);
    sx += lx;
    sy += ly;
    sxx += lx * lx;
    sxy += lx * ly;
  }
  const double d = static_cast<double>(n) * sxx - sx * sx;
  return d != 0 ? (static_cast<double>(n) * sxy - sx * sy) / d : std::nan("");
}

double LoadAverage1() {
  std::ifstream f("/proc/loadavg");
  double load = std::nan("");
  f >> load;
  return load;
}

}  // namespace pneuma::bench
