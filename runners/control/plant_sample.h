#pragma once
// What a controller sees of the plant at one tick, sized for the protocol's
// 64 actuators (no allocation).
#include <array>
#include <cstdint>

#include "pneuma/hardware/protocol/wire_protocol.h"  // kMaxActuators: the protocol's cap

namespace pneuma {

struct PlantSample {
  double t = 0;                ///< plant time [s] (from the run's HELLO)
  uint64_t received_ns = 0;    ///< controller clock when it arrived [ns]
  uint32_t seq = 0;
  int n_act = 0;
  double p_c = 0, p_r = 0;     ///< [Pa]
  std::array<double, kMaxActuators> p{}, v{}, v_dot{};  ///< [Pa], [m^3], [m^3/s]
  uint64_t bad_mask = 0;       ///< bit a: actuator a's data is unusable
  /// Set once the sample has been answered: u_answered[a] is the command sent
  /// for it, which the valves hold until the next sample. A planner handed
  /// an answered sample plans for the next tick (its policy's first use).
  bool answered = false;
  std::array<double, kMaxActuators> u_answered{};
};

/// COMMAND flag bits the controllers set (wire protocol).
inline constexpr uint16_t kReplySafe = 1, kReplyPastHorizon = 2;

struct ReplyOutcome {
  uint16_t flags = 0;
  uint64_t policy_age_ns = 0;      ///< now - the policy's sample time (0 without a policy)
  bool first_use_of_policy = false;  ///< this reply is the first from a new policy
  /// When first_use: that policy's ready time - its sample time (state
  /// received to policy published: the planner's wait plus its solve).
  uint64_t policy_lag_ns = 0;
  uint64_t policy_first_use_age_ns = 0;  ///< when first_use: now - that policy's sample time
  /// The streamed target (StreamedTarget::stamp) these commands were
  /// computed from; 0: none (no stream, or not active yet).
  uint64_t reference_stamp = 0;
};

}  // namespace pneuma
