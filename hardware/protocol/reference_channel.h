#pragma once
// Controller side of the reference channel (docs/reference-channel.md) as a
// pure state machine, in the style of ProtocolSession: datagram bytes, their
// source, the controller's clock and what it knows of the run go in; the ACK
// or FAULT to send comes out. No sockets, no clock reads, no allocation.
#include <array>
#include <cstddef>
#include <cstdint>

#include "pneuma/hardware/protocol/peer_address.h"
#include "pneuma/hardware/protocol/rate_limiter.h"
#include "pneuma/hardware/protocol/wire_protocol.h"

namespace pneuma {

/// A commander holds the channel while its last REFERENCE is younger than this: 1 s.
inline constexpr std::int64_t kCommanderLeaseNs = 1000000000;
/// Validity bounds of a REFERENCE's values.
inline constexpr double kMaxReferencePressurePa = 2e6;  ///< pressures in (0, 2e6] Pa
inline constexpr double kMaxReferenceTorqueNm = 100.0;  ///< |tau| <= 100 N m

struct ReferenceChannelSettings {
  int n_act = 1;  ///< the controller's actuators, 1..64 (a REFERENCE must carry the same)
  std::int64_t lease_ns = kCommanderLeaseNs;
  /// Min gap between the FAULT 4s that answer malformed datagrams (drops) [ns].
  /// An invalid but well-formed REFERENCE is answered every time: its FAULT
  /// names the problem for the commander that sent it.
  std::int64_t drop_fault_interval_ns = kDefaultFaultIntervalNs;
  /// With a key every datagram must carry a valid tag, else it is dropped and
  /// never answered; replies are encoded with the same key. Not owned.
  const AuthKey* key = nullptr;
};

/// What the channel needs of the run when a REFERENCE arrives.
struct ReferenceRunView {
  bool in_run = false;      ///< a run is open (the driver's HELLO accepted)
  double plant_time = 0.0;  ///< the run's plant time [s]
};

enum class ReferenceVerdict : std::uint8_t {
  kDropped,   ///< malformed, wrong type or unauthenticated (maybe a rate-limited FAULT 4)
  kAccepted,  ///< ACK; accepted() holds it, t_start resolved
  kRepeated,  ///< seq not newer than the last accepted: the last ACK again, nothing changed
  kInvalid,   ///< FAULT 4 naming the problem; nothing changed
  kBusy,      ///< another commander holds the channel: FAULT 5
};
const char* ReferenceVerdictName(ReferenceVerdict verdict);

/// Outcome of one datagram. Replies go to `to` (its source).
struct ReferenceAction {
  ReferenceVerdict verdict = ReferenceVerdict::kDropped;
  PeerAddress to{};
  bool send_ack = false;
  ReferenceAckMessage ack;
  bool send_fault = false;
  FaultMessage fault;
  DecodeResult decode = DecodeResult::kOk;  ///< kDropped from decoding: why
};

struct ReferenceCounters {
  std::uint64_t accepted = 0, repeated = 0, invalid = 0, busy = 0;
  std::uint64_t malformed = 0;        ///< Decode* rejected it (unauthenticated counted apart)
  std::uint64_t wrong_type = 0;       ///< well formed, not a REFERENCE
  std::uint64_t unauthenticated = 0;  ///< with a key: no or a wrong tag
  std::uint64_t commanders = 0;       ///< times a commander took the channel
  std::uint64_t faults_sent = 0, faults_suppressed = 0;
  std::uint64_t Refused() const { return invalid + busy; }
  std::uint64_t Dropped() const { return malformed + wrong_type + unauthenticated; }
};

class ReferenceChannel {
 public:
  /// Throws std::invalid_argument for n_act outside 1..64, a lease <= 0 or a
  /// negative fault interval.
  explicit ReferenceChannel(const ReferenceChannelSettings& settings);

  /// Handles one datagram from `from` received at now_ns (controller clock).
  ReferenceAction Handle(const std::uint8_t* data, std::size_t size, PeerAddress from,
                         std::int64_t now_ns, const ReferenceRunView& run);

  /// The last accepted REFERENCE, t_start resolved ("now" replaced by the
  /// plant time at receipt, 0 before any run). Valid once accepted >= 1.
  const ReferenceMessage& accepted() const { return accepted_; }
  bool has_commander() const { return has_holder_; }
  PeerAddress commander() const { return holder_; }
  /// The holder's lease at now_ns (its last accepted REFERENCE < lease_ns ago).
  bool commander_live(std::int64_t now_ns) const;
  const ReferenceCounters& counters() const { return counters_; }
  const ReferenceChannelSettings& settings() const { return settings_; }

  /// True when m's mode, n_points, t_start, dt and values are valid for
  /// n_act actuators; else false with the FAULT 4 reason in text.
  static bool Validate(const ReferenceMessage& m, int n_act, char* text, std::size_t capacity);

 private:
  void Drop(DecodeResult decode, const Header* authentic, std::int64_t now_ns, ReferenceAction* action);
  void Refuse(ReferenceVerdict verdict, std::uint32_t code, const Header& h, const char* text,
              ReferenceAction* action);
  void Accept(const ReferenceRunView& run, std::int64_t now_ns, PeerAddress from, ReferenceAction* action);

  ReferenceChannelSettings settings_;
  ReferenceCounters counters_;
  bool has_holder_ = false;
  PeerAddress holder_{};
  std::int64_t lease_from_ns_ = 0;
  bool has_seq_ = false;        // the holder's seq baseline
  std::uint32_t last_seq_ = 0;
  ReferenceAckMessage last_ack_;
  ReferenceMessage scratch_;    // decode target: a refused REFERENCE never touches accepted_
  ReferenceMessage accepted_;
  RateLimiter drop_faults_;
};

}  // namespace pneuma
