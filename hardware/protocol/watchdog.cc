#include "pneuma/hardware/protocol/watchdog.h"

#include <stdexcept>

namespace pneuma {

DriverWatchdog::DriverWatchdog(const WatchdogSettings& settings) : settings_(settings) {
  if (settings.trip_ticks < 1)
    throw std::invalid_argument("DriverWatchdog: trip_ticks must be >= 1");
}

bool DriverWatchdog::OnValidCommand() {
  served_ = true;
  missed_ = 0;
  const bool ended = safe_mode_;
  safe_mode_ = false;
  return ended;
}

WatchdogTick DriverWatchdog::OnTick() {
  WatchdogTick tick;
  if (served_) {
    served_ = false;
  } else if (missed_ < settings_.trip_ticks) {
    // Saturate: a long outage must not overflow, and the trip fires once.
    if (++missed_ == settings_.trip_ticks) {
      safe_mode_ = true;
      ++trips_;
      tick.send_fault = true;
    }
  }
  tick.safe_mode = safe_mode_;
  return tick;
}

}  // namespace pneuma
