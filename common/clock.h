#pragma once
// The one monotonic clock: CLOCK_MONOTONIC, which is also std::chrono::
// steady_clock on Linux. The wire protocol's t_ns, the planner's policy
// stamps, the loops' deadlines and every measured duration use it, so stamps
// from different threads and processes on one machine compare directly.
#include <time.h>

#include <cstdint>

namespace pneuma {

/// CLOCK_MONOTONIC in ns.
inline std::int64_t MonoNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

/// The same in seconds, for durations (differences) in wall time.
inline double MonoSeconds() { return static_cast<double>(MonoNs()) * 1e-9; }

}  // namespace pneuma
