#pragma once
// The one bad-sensor rule (spec Validity, "bad sensor data"): used by the
// protocol session on every STATE it receives and by the in-process plant
// path (runners/control/rig_plant.cc), so the UDP and the in-process loops
// vent exactly the same actuators. Allocation-free: it runs on the reply path.
#include <cmath>
#include <cstdint>

#include "pneuma/hardware/protocol/wire_protocol.h"

namespace pneuma {

/// p_c and p_r both finite and positive; otherwise every actuator is bad.
inline bool SupplyPressuresValid(const StateMessage& s) {
  return std::isfinite(s.p_c) && s.p_c > 0 && std::isfinite(s.p_r) && s.p_r > 0;
}

/// Actuator i's sample is usable: its valid byte set, p and v finite and
/// positive, v_dot finite.
inline bool ActuatorSampleValid(const StateMessage& s, int i) {
  return s.valid[i] && std::isfinite(s.p[i]) && s.p[i] > 0 && std::isfinite(s.v[i]) && s.v[i] > 0 &&
         std::isfinite(s.v_dot[i]);
}

/// Bit i set when actuator i (of the first n_act) is unusable; every bit when
/// the supply or room pressure is. supply_bad (optional) says which case.
inline std::uint64_t BadSensorMask(const StateMessage& s, int n_act, bool* supply_bad = nullptr) {
  const bool supply_ok = SupplyPressuresValid(s);
  if (supply_bad) *supply_bad = !supply_ok;
  if (!supply_ok) return n_act >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << n_act) - 1;
  std::uint64_t mask = 0;
  for (int i = 0; i < n_act; ++i)
    if (!ActuatorSampleValid(s, i)) mask |= std::uint64_t{1} << i;
  return mask;
}

}  // namespace pneuma
