#pragma once
// A lockstep in-process driver over the simulated plant, for deterministic
// closed-loop tests without sockets: each WriteCommands (or SkipTick) closes
// the current tick and advances the plant by one tick. The driver-side rules
// of docs/wire-protocol.md apply as on the UDP rig: commands clamped to the
// valve's hardware range, the last valid command held, and the watchdog
// (three consecutive ticks without a valid command -> every valve to the
// safe value -1 V, state flag bit 0, one FAULT 3 per trip).
#include <cstdint>
#include <memory>

#include "pneuma/hardware/protocol/driver.h"
#include "pneuma/hardware/sim/rig_config.h"
#include "pneuma/hardware/sim/sim_rig.h"
#include "pneuma/hardware/protocol/watchdog.h"

namespace pneuma {

class InProcessDriver final : public Driver {
 public:
  /// Builds the plant; throws std::invalid_argument on a bad config. The
  /// first state (seq 0, t_ns 0) is the plant's initial reading; until a
  /// command arrives every valve holds the safe value.
  explicit InProcessDriver(const RigConfig& config, const WatchdogSettings& watchdog = {});

  int n_act() const override;
  double rate_hz() const override;
  bool ReadState(StateSnapshot& out) override;
  void WriteCommands(const double* u, int n) override;
  std::int64_t NowNs() const override;
  bool Healthy() const override;

  /// Closes the current tick without a command (the controller missed its
  /// deadline) and advances the plant with the held (or safe) commands.
  void SkipTick();

  const SimRig& plant() const { return rig_; }
  const DriverWatchdog& watchdog() const { return watchdog_; }
  bool safe_mode() const { return watchdog_.safe_mode(); }
  /// Commands applied over the last tick [V] (n_act entries).
  const double* applied() const { return applied_; }
  std::uint64_t ticks() const { return ticks_; }
  std::uint64_t valid_commands() const { return valid_commands_; }
  std::uint64_t invalid_commands() const { return invalid_commands_; }
  std::uint64_t missed_ticks() const { return missed_ticks_; }
  /// FAULT code 3 messages the UDP rig would have sent (one per trip).
  std::uint64_t watchdog_faults() const { return watchdog_faults_; }

 private:
  void CloseTick(bool served);
  void Publish(const RigSensors& s);

  SimRig rig_;
  DriverWatchdog watchdog_;
  StateSnapshot state_;
  double held_[kMaxActuators];
  double applied_[kMaxActuators];
  std::uint64_t ticks_ = 0;
  std::uint64_t valid_commands_ = 0;
  std::uint64_t invalid_commands_ = 0;
  std::uint64_t missed_ticks_ = 0;
  std::uint64_t watchdog_faults_ = 0;
};

/// Copies plant readings into a wire STATE (payload fields and n_act; the
/// caller sets seq, t_ns and flags).
void FillStateMessage(const RigSensors& sensors, StateMessage& out);

}  // namespace pneuma
