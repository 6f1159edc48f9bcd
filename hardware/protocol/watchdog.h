#pragma once
// Driver side of the deadline rule (spec "Deadlines and the watchdog"): after
// three consecutive ticks without a valid COMMAND the driver goes to its safe
// value and reports FAULT code 3 once; the next valid COMMAND ends it. Pure
// counting, no clock: the driver calls it at its own tick boundaries.
#include <cstdint>

namespace pneuma {

struct WatchdogSettings {
  int trip_ticks = 3;          ///< consecutive ticks without a valid COMMAND that trip it, >= 1
  double safe_value_v = -1.0;  ///< valve command in safe mode [V] (vent)
};

/// Result of closing one tick.
struct WatchdogTick {
  bool safe_mode = false;   ///< apply safe_value_v to every valve, set kStateFlagSafeMode
  bool send_fault = false;  ///< this tick tripped the watchdog: send FAULT code 3 (once per trip)
};

class DriverWatchdog {
 public:
  /// Throws std::invalid_argument when trip_ticks < 1.
  explicit DriverWatchdog(const WatchdogSettings& settings = {});

  /// A valid COMMAND arrived: the tick counts as served and safe mode ends.
  /// Returns true when this call ended safe mode.
  bool OnValidCommand();

  /// Closes the current tick: call once per tick when its reply window ends,
  /// just before the next STATE is sent.
  WatchdogTick OnTick();

  bool safe_mode() const { return safe_mode_; }
  double safe_value() const { return settings_.safe_value_v; }  ///< [V]
  int missed_ticks() const { return missed_; }  ///< consecutive ticks without a valid COMMAND
  std::uint64_t trips() const { return trips_; }

 private:
  WatchdogSettings settings_;
  bool served_ = false;  // a valid COMMAND arrived in the current tick
  bool safe_mode_ = false;
  int missed_ = 0;
  std::uint64_t trips_ = 0;
};

}  // namespace pneuma
