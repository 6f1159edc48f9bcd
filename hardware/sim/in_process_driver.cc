#include "pneuma/hardware/sim/in_process_driver.h"

#include <algorithm>
#include <cmath>

namespace pneuma {

void FillStateMessage(const RigSensors& s, StateMessage& out) {
  out.header.type = MessageType::kState;
  out.header.n_act = static_cast<std::uint16_t>(s.n_act);
  out.p_c = s.p_c;
  out.p_r = s.p_r;
  for (int i = 0; i < s.n_act; ++i) {
    out.p[i] = s.p[i];
    out.v[i] = s.v[i];
    out.v_dot[i] = s.v_dot[i];
    out.valid[i] = s.valid[i];
  }
}

InProcessDriver::InProcessDriver(const RigConfig& config, const WatchdogSettings& watchdog)
    : rig_(config), watchdog_(watchdog) {
  std::fill(held_, held_ + kMaxActuators, watchdog_.safe_value());
  std::fill(applied_, applied_ + kMaxActuators, watchdog_.safe_value());
  Publish(rig_.sensors());
}

int InProcessDriver::n_act() const { return rig_.n_act(); }
double InProcessDriver::rate_hz() const { return rig_.config().rate_hz; }
std::int64_t InProcessDriver::NowNs() const { return rig_.now_ns(); }
bool InProcessDriver::Healthy() const { return rig_.healthy(); }

bool InProcessDriver::ReadState(StateSnapshot& out) {
  out = state_;
  return true;
}

void InProcessDriver::WriteCommands(const double* u, int n) {
  bool valid = u != nullptr && n == rig_.n_act();
  for (int i = 0; valid && i < n; ++i) valid = std::isfinite(u[i]);
  if (valid) {
    const RigConfig& c = rig_.config();
    for (int i = 0; i < n; ++i) held_[i] = std::clamp(u[i], c.u_min, c.u_max);
    watchdog_.OnValidCommand();
    ++valid_commands_;
  } else {
    ++invalid_commands_;
  }
  CloseTick(valid);
}

void InProcessDriver::SkipTick() { CloseTick(false); }

void InProcessDriver::CloseTick(bool served) {
  if (!served) ++missed_ticks_;
  const WatchdogTick tick = watchdog_.OnTick();
  if (tick.send_fault) ++watchdog_faults_;
  const int n = rig_.n_act();
  for (int i = 0; i < n; ++i) applied_[i] = tick.safe_mode ? watchdog_.safe_value() : held_[i];
  const RigSensors& s = rig_.Advance(applied_);
  ++ticks_;
  Publish(s);
}

void InProcessDriver::Publish(const RigSensors& s) {
  FillStateMessage(s, state_);
  state_.header.seq = static_cast<std::uint32_t>(ticks_);
  state_.header.t_ns = static_cast<std::uint64_t>(s.t_ns);
  state_.header.flags = static_cast<std::uint16_t>((watchdog_.safe_mode() ? kStateFlagSafeMode : 0) |
                                                   (s.stale ? kStateFlagStale : 0));
}

}  // namespace pneuma
