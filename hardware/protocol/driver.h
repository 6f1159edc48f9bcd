#pragma once
// The hardware driver as the controller sees it: read the newest state,
// write one command per actuator, read the driver's clock. Implemented in
// process over the simulated plant (InProcessDriver, lockstep, deterministic)
// and, over the wire protocol, by the controller's UDP session; a controller
// loop written against this interface runs unchanged on either.
#include <cstdint>

#include "pneuma/hardware/protocol/wire_protocol.h"

namespace pneuma {

/// One sample of the rig, with the meaning of a wire STATE (docs/wire-protocol.md):
/// header.seq +1 per tick, header.t_ns the driver's clock at the sample,
/// header.flags kStateFlagSafeMode / kStateFlagStale, header.n_act; p_c, p_r
/// and per actuator p [Pa], v [m^3], v_dot [m^3/s], valid.
using StateSnapshot = StateMessage;

class Driver {
 public:
  virtual ~Driver() = default;

  virtual int n_act() const = 0;
  virtual double rate_hz() const = 0;  ///< the driver's tick rate [Hz]

  /// Copies the newest state into out. Returns false when no state exists
  /// yet; a state already read is returned again (compare header.seq).
  virtual bool ReadState(StateSnapshot& out) = 0;

  /// The command answering the newest state: n valve commands [V]. n must
  /// equal n_act() and every u finite, else the write is not a valid command
  /// (it is ignored and counts as a missed tick for the watchdog).
  virtual void WriteCommands(const double* u, int n) = 0;

  /// The driver's clock [ns] (simulated time for an in-process plant).
  virtual std::int64_t NowNs() const = 0;

  /// False when the driver cannot serve states any more (plant failure,
  /// lost link). A watchdog trip alone is not unhealthy: it is reported in
  /// the state flags.
  virtual bool Healthy() const = 0;
};

}  // namespace pneuma
