#pragma once
// Controller side of the wire protocol as a pure state machine: datagram
// bytes, their source and the controller's clock go in; what to send back
// comes out. No sockets and no clock reads, so every rule is unit-testable
// and the reply path never allocates.
#include <array>
#include <cstddef>
#include <cstdint>

#include "pneuma/hardware/protocol/peer_address.h"
#include "pneuma/hardware/protocol/rate_limiter.h"
#include "pneuma/hardware/protocol/wire_protocol.h"

namespace pneuma {

/// Run lease (spec "Run lease, reconnect and shutdown"): 0.25 s.
inline constexpr std::int64_t kRunLeaseNs = 250000000;
/// Plausibility limits (spec "Plausibility"): a STATE newer by more than
/// this many seqs, or stamped more than this far beyond the newest accepted
/// t_ns, is dropped as implausible.
inline constexpr std::uint32_t kMaxSeqJump = 65536;
inline constexpr std::uint64_t kMaxTimeJumpNs = 60000000000ull;

/// Controller configuration of a session.
/// Every FAULT the session sends is rate-limited, one limiter per kind so a
/// flood of one kind (junk from a stranger) cannot starve another (the
/// rejection a misconfigured driver needs). What a limit holds back is
/// counted; bad-sensor episodes held back are reported by the next FAULT 1
/// the limit lets through if they are still going on.
struct SessionSettings {
  int n_act = 1;                                   ///< actuators the controller plans for, 1..64
  double rate_hz = 100.0;                          ///< controller rate sent in HELLO replies [Hz]
  std::int64_t protocol_fault_interval_ns = kDefaultFaultIntervalNs;  ///< min gap between drop FAULTs (code 4) [ns]
  std::int64_t hello_fault_interval_ns = kDefaultFaultIntervalNs;     ///< min gap between HELLO rejections (code 4) [ns]
  std::int64_t sensor_fault_interval_ns = kDefaultFaultIntervalNs;    ///< min gap between FAULT 1s per actuator [ns]
  std::int64_t busy_fault_interval_ns = kDefaultFaultIntervalNs;      ///< min gap between FAULT 5s (busy) [ns]
  /// A run is live (protected from other peers' HELLOs) while its peer's
  /// last valid STATE, or its HELLO before the first STATE, is younger than this [ns].
  std::int64_t lease_ns = kRunLeaseNs;
  /// The controller's planning tick (the problem's dt) [s]: a HELLO whose
  /// rate_hz differs from 1 / tick_s (relative 1e-9) is refused with FAULT 4
  /// naming both and the fix. 0: any rate (a controller without a tick).
  double tick_s = 0.0;
  /// Authentication (spec "Authentication (optional)"): with a key every
  /// datagram must carry a valid tag, else it is dropped as unauthenticated
  /// and never answered (nor is any datagram failing an earlier check: its
  /// source is unknown); the caller encodes replies with the same key.
  /// Not owned; must outlive the session.
  const AuthKey* key = nullptr;
};

/// Why the session dropped a datagram (never answered except by the
/// rate-limited FAULT code 4).
enum class DropReason : std::uint8_t {
  kNone,
  kMalformed,   ///< Decode* rejected it; SessionAction::decode says why
  kWrongType,   ///< well formed, but a type the controller does not take (COMMAND)
  kNoRun,       ///< STATE before any HELLO
  kOtherPeer,   ///< STATE or FAULT from a source other than the run's peer (or before any run)
  kWrongNAct,   ///< STATE or FAULT whose n_act differs from the controller's
  kImplausible, ///< STATE whose seq or t_ns jumps too far ahead (never answered)
  kUnauthenticated,  ///< with a key: no or a wrong tag (never answered)
  kReplayedHello,    ///< with a key: the peer's HELLO not newer than its run's (never answered)
};
const char* DropReasonName(DropReason reason);

/// What the controller sends for one datagram handled.
enum class SessionReply : std::uint8_t {
  kNone,
  kHello,    ///< SessionAction::hello, complete
  kCommand,  ///< a COMMAND for the newest accepted STATE (see SessionAction)
};

/// Why a HELLO opened no run (SessionAction::hello_refused).
enum class HelloRefusal : std::uint8_t {
  kNone,
  kWrongNAct,  ///< answered by FAULT 4 (rate limit permitting)
  kWrongRate,  ///< the HELLO's rate_hz is not 1 / tick_s: FAULT 4 (rate limit permitting)
  kBusy,       ///< another peer's run is live: FAULT 5 (rate limit permitting)
};

/// The outcome of ProtocolSession::Handle. Every datagram it asks for goes
/// to `to`, the source of the datagram handled: first the reply, then the
/// fault if send_fault.
struct SessionAction {
  SessionReply reply = SessionReply::kNone;
  PeerAddress to{};

  /// reply == kHello: same seq and t_ns as the HELLO, own rate_hz and n_act.
  HelloMessage hello;

  /// reply == kCommand: header of the COMMAND. seq and t_ns echo the STATE
  /// datagram answered (so the driver can match it), n_act is the
  /// controller's, flags has kCommandFlagSafeValue when safe_mask != 0. The
  /// controller adds kCommandFlagPastHorizon if needed, fills policy_age_ns
  /// and u from ProtocolSession::latest_state() at plant_time(), and gives
  /// every actuator in safe_mask its u_safe.
  Header command_header{MessageType::kCommand};
  std::uint64_t safe_mask = 0;  ///< bit i: actuator i has bad sensor data in the newest state
  bool state_advanced = false;  ///< the STATE was newer: latest_state() / plant_time() changed

  bool new_run = false;         ///< a HELLO was accepted: controller state from the old run is void
  HelloRefusal hello_refused = HelloRefusal::kNone;
  bool fault_received = false;  ///< a FAULT from the driver: see last_fault_received()

  bool send_fault = false;
  FaultMessage fault;           ///< send_fault: complete (code 1 bad sensor, 4 protocol or 5 busy)

  DropReason drop = DropReason::kNone;
  DecodeResult decode = DecodeResult::kOk;  ///< drop == kMalformed: the reason
};

/// Counters of everything the session saw; drops by reason.
struct SessionCounters {
  std::array<std::uint64_t, kDecodeResultCount> malformed{};  ///< by DecodeResult; [kOk] stays 0
  std::uint64_t wrong_type = 0;
  std::uint64_t no_run = 0;
  std::uint64_t other_peer = 0;
  std::uint64_t wrong_n_act = 0;
  std::uint64_t implausible_seq = 0;  ///< STATEs newer by more than kMaxSeqJump
  std::uint64_t implausible_time = 0; ///< STATEs stamped more than kMaxTimeJumpNs ahead
  std::uint64_t unauthenticated = 0;  ///< with a key: datagrams without a valid tag
  std::uint64_t replayed_hellos = 0;  ///< with a key: the peer's HELLO with t_ns <= its run's

  std::uint64_t faults_other_peer = 0;  ///< FAULTs not from the run's peer: ignored, never answered

  std::uint64_t hellos_accepted = 0;
  std::uint64_t hellos_rejected = 0;  ///< wrong n_act or rate, answered by FAULT 4 (rate limit permitting)
  std::uint64_t hellos_wrong_rate = 0;  ///< of which: rate_hz is not the controller's tick
  std::uint64_t hello_faults_suppressed = 0;  ///< rejections held back by their rate limit
  std::uint64_t hellos_busy = 0;              ///< another peer's HELLO during a live run (FAULT 5)
  std::uint64_t busy_faults_sent = 0;
  std::uint64_t busy_faults_suppressed = 0;   ///< FAULT 5s held back by their rate limit
  std::uint64_t states_newer = 0;
  std::uint64_t states_duplicate = 0;
  std::uint64_t states_older = 0;
  std::uint64_t faults_received = 0;

  std::uint64_t bad_sensor_episodes = 0;  ///< per actuator; one FAULT 1 may report several
  std::uint64_t bad_sensor_faults_sent = 0;
  std::uint64_t bad_sensor_faults_suppressed = 0;  ///< episodes whose FAULT 1 the per-actuator limit held back
  std::uint64_t protocol_faults_sent = 0;        ///< FAULT 4, drops and rejected HELLOs
  std::uint64_t protocol_faults_suppressed = 0;  ///< drop FAULTs held back by the rate limit

  std::uint64_t Dropped() const;  ///< sum of every drop reason (busy HELLOs are answered, not dropped)
};

class ProtocolSession {
 public:
  /// Throws std::invalid_argument for n_act outside 1..64, a non-finite or
  /// non-positive rate_hz, a negative fault interval, a lease <= 0 or a
  /// negative or non-finite tick_s.
  explicit ProtocolSession(const SessionSettings& settings);

  /// Handles one received datagram from `from`; now_ns is the controller's
  /// monotonic clock [ns] (the rate limits and the run lease).
  SessionAction Handle(const std::uint8_t* data, std::size_t size, PeerAddress from,
                       std::int64_t now_ns);

  const SessionSettings& settings() const { return settings_; }
  bool in_run() const { return in_run_; }
  PeerAddress peer() const { return peer_; }               ///< valid when in_run()
  double peer_rate_hz() const { return peer_rate_hz_; }    ///< the driver's HELLO rate [Hz]
  std::uint64_t hello_t_ns() const { return t_ns_hello_; }  ///< time base of the run [ns]
  std::uint64_t runs() const { return counters_.hellos_accepted; }

  /// True once the run has a baseline STATE; latest_state() is then the
  /// newest accepted STATE of the run.
  bool has_state() const { return has_state_; }
  const StateMessage& latest_state() const { return latest_; }
  /// Plant time [s]: the largest (t_ns - t_ns_hello) * 1e-9 of the run's
  /// accepted STATEs, starting at 0 at the HELLO; never decreases in a run.
  double plant_time() const { return plant_time_s_; }
  /// Actuators currently in a bad-sensor episode (bit i = actuator i).
  std::uint64_t bad_mask() const { return bad_mask_; }

  /// True while the run's peer holds the lease at now_ns (spec "Run lease").
  bool run_live(std::int64_t now_ns) const;

  /// The shutdown pair (spec: a controller that stops sends its last
  /// all-safe COMMAND, then FAULT 6). The COMMAND header echoes the newest
  /// accepted STATE (flags: safe value); the caller fills u with u_safe.
  /// Meaningful only when in_run().
  Header ShutdownCommandHeader() const;
  FaultMessage ShutdownFault(std::string_view reason) const;

  const FaultMessage& last_fault_received() const { return last_fault_; }
  const SessionCounters& counters() const { return counters_; }

 private:
  void HandleHello(const std::uint8_t* data, std::size_t size, PeerAddress from,
                   std::int64_t now_ns, SessionAction* action);
  void HandleState(const std::uint8_t* data, std::size_t size, PeerAddress from,
                   std::int64_t now_ns, SessionAction* action);
  void HandleFault(const std::uint8_t* data, std::size_t size, PeerAddress from,
                   std::int64_t now_ns, SessionAction* action);
  // Counts the drop and, rate limit permitting, asks for a FAULT 4.
  // authentic: the header passed the CRC, so its seq and t_ns can be echoed.
  // answer false: the dropped datagram was a FAULT, which is never answered.
  void Drop(DropReason reason, DecodeResult decode, const Header* authentic,
            std::int64_t now_ns, SessionAction* action, bool answer = true);
  void UpdateBadSensors(const StateMessage& state, std::int64_t now_ns, SessionAction* action);
  void RefuseHello(HelloRefusal why, const Header& h, std::int64_t now_ns, SessionAction* action);
  bool Implausible(const Header& h);

  SessionSettings settings_;
  SessionCounters counters_;

  bool in_run_ = false;
  PeerAddress peer_{};
  double peer_rate_hz_ = 0.0;
  std::uint64_t t_ns_hello_ = 0;
  std::int64_t lease_from_ns_ = 0;
  double hello_rate_ = 0.0;  // rate_hz of the HELLO being refused (its FAULT 4 reason)  // controller clock of the peer's last valid STATE (or its HELLO)

  bool has_state_ = false;
  std::uint32_t last_seq_ = 0;
  double plant_time_s_ = 0.0;
  std::uint64_t bad_mask_ = 0;
  StateMessage latest_;
  StateMessage scratch_;  // decode target, so a rejected STATE never touches latest_

  std::uint64_t unreported_mask_ = 0;  // episodes begun whose FAULT 1 the rate limit held back
  std::uint64_t held_back_episodes_ = 0;  // since the last FAULT 1 sent
  RateLimiter drop_faults_;
  RateLimiter hello_faults_;
  RateLimiter busy_faults_;
  std::array<RateLimiter, kMaxActuators> sensor_faults_;  // one per actuator
  FaultMessage last_fault_;
};

/// Driver side of "Opening a run" and "Run lease, reconnect and shutdown"
/// as a pure state machine on a caller-supplied clock: when to (re)send
/// HELLO, and what FAULT 5 / FAULT 4 "STATE before HELLO" / FAULT 6 mean
/// for the driver. The driver does the I/O and asks HelloDue() each time
/// it could send.
struct DriverLinkSettings {
  std::int64_t hello_interval_ns = 500000000;  ///< HELLO retry without a reply; the reconnect limit [ns]
  std::int64_t busy_retry_ns = 250000000;      ///< HELLO retry after FAULT 5 while opening [ns]
  int reconnect_after_ticks = 20;              ///< ticks without a valid COMMAND that start reconnecting
};

/// FAULT 4 reason the controller sends for a STATE outside any run: the
/// driver's cue that the controller restarted.
inline constexpr std::string_view kNoRunReason = "STATE before HELLO";

class DriverLink {
 public:
  /// Throws std::invalid_argument for non-positive intervals or tick count.
  explicit DriverLink(const DriverLinkSettings& settings = {});

  /// True when a HELLO should go out at now_ns: while opening, at once and
  /// then every hello_interval_ns (every busy_retry_ns once a FAULT 5 came); in a run,
  /// only while reconnecting and at most every hello_interval_ns.
  bool HelloDue(std::int64_t now_ns) const;
  void HelloSent(std::uint32_t seq, std::int64_t now_ns);
  /// A HELLO reply: true when it answers one of this episode's HELLOs (the
  /// run is then open, or re-opened: a reconnect).
  bool OnHelloReply(std::uint32_t seq);
  /// A FAULT from the controller; returns true for FAULT 6 (shutdown).
  bool OnFault(const FaultMessage& fault, std::int64_t now_ns);
  /// The driver closed a tick; commanded: a valid COMMAND of the run
  /// arrived in it, in time or late (a late one still shows the controller
  /// holds the run, so a slow link does not restart it).
  void OnTick(bool commanded);

  bool connected() const { return connected_; }
  /// In a run and re-sending HELLO (FAULT 4 "STATE before HELLO" since the
  /// last valid COMMAND, or reconnect_after_ticks unserved ticks).
  bool reconnecting() const;
  bool shutdown_received() const { return shutdown_; }
  std::uint64_t reconnects() const { return reconnects_; }
  std::uint64_t busy_faults() const { return busy_; }

 private:
  DriverLinkSettings settings_;
  bool connected_ = false;
  bool any_sent_ = false;
  bool no_run_fault_ = false;
  bool shutdown_ = false;
  bool busy_while_opening_ = false;
  int unserved_ticks_ = 0;
  std::int64_t next_hello_ns_ = 0;
  std::int64_t last_hello_ns_ = 0;
  std::uint32_t episode_first_seq_ = 0;  // HELLOs of the current opening / reconnect episode
  std::uint32_t next_seq_ = 0;
  bool in_episode_ = false;
  std::uint64_t reconnects_ = 0;
  std::uint64_t busy_ = 0;
};

}  // namespace pneuma
