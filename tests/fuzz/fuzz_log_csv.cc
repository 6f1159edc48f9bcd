// Identification logs (runners/sysid/log_csv.h): any text either parses or
// fails with LogError. A log that parses has equal-length columns of finite
// values, strictly increasing time, positive pressures and volumes, and its
// helpers (median interval, contiguity, slices) work on it.
#include <cmath>
#include <string>

#include "pneuma/runners/sysid/log_csv.h"
#include "tests/fuzz/fuzz_targets.h"

namespace pneuma::fuzz {

int FuzzLogCsv(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  sysid::SysidLog log;
  try {
    // Two rows suffice here, so short inputs reach the accepted path; the
    // real minimum (kMinLogRows) is only a count check.
    log = sysid::ParseLogCsv(text, "fuzz.csv", 2);
  } catch (const sysid::LogError&) {
    return 0;
  }
  const std::size_t n = log.size();
  FuzzCheck(n >= 2, "an accepted log has min_rows rows");
  for (const auto* c : {&log.u, &log.p, &log.v, &log.v_dot, &log.p_c, &log.p_r})
    FuzzCheck(c->size() == n, "every column has size() values");
  for (std::size_t k = 0; k < n; ++k) {
    for (const auto* c : {&log.t, &log.u, &log.p, &log.v, &log.v_dot, &log.p_c, &log.p_r})
      FuzzCheck(std::isfinite((*c)[k]), "every value is finite");
    FuzzCheck(log.p[k] > 0 && log.v[k] > 0 && log.p_r[k] > 0 && log.p_c[k] > log.p_r[k], "pressures and volume valid");
    FuzzCheck(k == 0 || log.t[k] > log.t[k - 1], "time strictly increases");
  }
  const double dt = log.MedianInterval();
  FuzzCheck(dt > 0 && std::isfinite(dt), "the median interval of an increasing time column is finite and > 0");
  std::size_t contiguous = 0;
  for (std::size_t k = 0; k < n; ++k) contiguous += log.Contiguous(k, dt);
  FuzzCheck(contiguous >= 1 && contiguous < n, "at least one step is contiguous, the last row starts none");
  const sysid::SysidLog half = log.Slice(n / 2, n + 5);
  FuzzCheck(half.size() == n - n / 2 && half.t.front() == log.t[n / 2], "a slice holds its rows");
  return 0;
}

}  // namespace pneuma::fuzz
