#pragma once
// A fault-injecting UDP relay for the wire protocol (`pneuma relay`), for
// soak tests of the control loop: it sits between a driver (the rig, whose
// --controller names the relay) and the controller, forwards both
// directions, and on a seeded schedule loses, delays, duplicates, reorders
// and corrupts datagrams, rewrites STATEs with bad sensor data (re-encoded
// with a valid CRC, so the controller's sensor validation is what gets
// tested), and sends copies of STATEs from a foreign socket (the controller
// must ignore them). It counts every fault it injects and, as an
// independent observer, checks the controller: every valid STATE it
// forwarded answered (and how fast, relay to relay), every COMMAND finite
// and within the controller's bounds, every STATE it made bad answered with
// the safe value on the bad actuators.
//
// Each driver source address gets its own upstream socket, as a NAT would:
// a restarted driver (new port) appears to the controller as a new peer, so
// datagrams of the old run still in flight are the controller's "other
// peer" drops, not part of the new run.
#include <array>
#include <atomic>
#include <cstdint>
#include <string>

namespace pneuma {

/// What the relay injects. Probabilities are per datagram and direction;
/// loss, corruption and reordering exclude each other (one draw),
/// duplication and foreign copies are drawn independently.
struct RelayFaults {
  std::uint64_t seed = 1;
  double from_s = 0.0;   ///< faults active from this many seconds after the relay started
  double until_s = 0.0;  ///< ... until this many (0: no end)
  double loss = 0.0;
  double duplicate = 0.0;
  double reorder = 0.0;   ///< held back and sent after the next datagram of its direction
  double corrupt = 0.0;   ///< one of: a flipped byte, a broken magic, a truncation (in turn)
  double foreign = 0.0;   ///< STATEs only: a copy sent from another socket
  double spike_every_s = 0.0;   ///< delay spikes (0: none): one per interval (seeded jitter)
  double spike_length_s = 0.06; ///< every datagram in a spike ...
  double spike_delay_s = 0.03;  ///< ... is held this long (past the driver's 3-tick watchdog)
  double sensor_every_s = 0.0;  ///< bursts of bad sensor data (0: none)
  double sensor_length_s = 0.1; ///< every STATE in a burst gets the burst's kind on one actuator
  /// The last blackout_s of the fault window (needs until_s) lose every
  /// datagram both ways: the rig vents, so recovery starts from a known upset.
  double blackout_s = 0.0;
};

struct RelayOptions {
  std::string listen = "udp://127.0.0.1:0";  ///< the driver sends here (its --controller)
  std::string to;                            ///< the controller, udp://HOST:PORT
  std::string bind = "udp://127.0.0.1:0";    ///< host of the relay's other sockets (port ignored)
  RelayFaults faults;
  double duration_s = 0.0;       ///< wall time [s] (0: until SIGINT / SIGTERM / stop)
  double rate_hz = 200.0;        ///< tick rate: a reply later than a tick counts late
  double u_min = -2.0, u_max = 2.0;  ///< the controller's command bounds [V]
  double u_safe = -1.0;              ///< the controller's safe value [V]
  std::string summary_path;      ///< the summary as JSON here (empty: none)
  bool force = false;            ///< the summary may replace a regular file
  std::string key_file;          ///< the link's key (hardware/key_file.h): checks and re-seals with it
  bool quiet = false;
  bool install_signal_handlers = true;
  const std::atomic<bool>* stop = nullptr;
  void (*on_bound)(int port, void* ctx) = nullptr;  ///< the listen port, once bound
  void* on_bound_ctx = nullptr;
};

/// Kinds of bad sensor data a burst writes (in turn, one kind per burst).
enum class SensorFault : std::uint8_t {
  kNanPressure,    ///< p = NaN
  kInfVolume,      ///< v = +inf
  kNegativePressure,  ///< p < 0
  kZeroVolume,     ///< v = 0
  kInvalidFlag,    ///< valid = 0
  kBadSupply,      ///< p_c = NaN: every actuator is bad
  kOutOfRange,     ///< p = 10 MPa, v = 1 m^3: implausible, but not "bad" by the spec's rules
  kValidByte,      ///< valid byte = 2 (CRC resealed): a protocol error, dropped
};
inline constexpr int kSensorFaultKinds = 8;
const char* SensorFaultName(SensorFault kind);

struct RelayDirectionCounts {
  std::uint64_t received = 0, sent = 0;
  std::uint64_t lost = 0, duplicated = 0, reordered = 0, delayed = 0;
  std::uint64_t blackout = 0;  ///< lost in the final blackout
  std::uint64_t flipped = 0, bad_magic = 0, truncated = 0;  ///< corruptions (bad CRC / magic / length)
  std::uint64_t queue_full = 0;  ///< delays not possible (queue full): sent at once
};

struct RelaySummary {
  RelayDirectionCounts up, down;  ///< up: driver -> controller, down: controller -> driver
  std::array<std::uint64_t, kSensorFaultKinds> sensor{};  ///< STATEs rewritten, per kind
  std::uint64_t spikes = 0, sensor_bursts = 0;
  std::uint64_t foreign_sent = 0;
  std::uint64_t foreign_commands = 0;  ///< COMMANDs the controller sent to the foreign socket (must be 0)
  std::uint64_t foreign_faults = 0;    ///< FAULTs it sent there (rate-limited FAULT 4)
  std::uint64_t foreign_other = 0;
  std::uint64_t driver_sources = 0;    ///< distinct driver addresses (restarts + 1)
  std::uint64_t hellos_up = 0, hello_replies_down = 0;

  // The relay's view of the controller.
  std::uint64_t states_tracked = 0;     ///< valid STATEs forwarded in the current run
  std::uint64_t states_answered = 0;    ///< ... answered by a COMMAND with their seq
  std::uint64_t states_unanswered = 0;  ///< ... never answered (> 1 s)
  std::uint64_t states_pending = 0;     ///< ... forwarded < 1 s before the end, not yet answered
  std::uint64_t states_orphaned = 0;    ///< STATEs of an older run forwarded after a restart (not tracked)
  std::uint64_t replies_late = 0;       ///< answered later than one tick (relay to relay)
  double reply_us_p50 = 0, reply_us_p99 = 0, reply_us_max = 0;
  std::uint64_t commands_checked = 0, commands_out_of_bounds = 0;
  double u_seen_min = 0, u_seen_max = 0;
  std::uint64_t sensor_replies_checked = 0, sensor_replies_safe = 0;
  std::uint64_t malformed_from_controller = 0;  ///< controller datagrams that did not decode (must be 0)

  std::int64_t started_mono_ns = 0;       ///< CLOCK_MONOTONIC at start
  std::int64_t faults_from_mono_ns = 0;   ///< ... when faults began
  std::int64_t faults_until_mono_ns = 0;  ///< ... when they ended (0: never)
  double wall_s = 0;
};

/// Exit codes of RunRelay.
inline constexpr int kRelayExitOk = 0;
inline constexpr int kRelayExitRuntimeError = 1;
inline constexpr int kRelayExitBadInput = 2;

/// Runs the relay until its duration, a signal or the stop flag. Never
/// throws: errors go to stderr as a kRelayExit* code.
int RunRelay(const RelayOptions& options, RelaySummary* summary = nullptr);

std::string RelaySummaryJson(const RelaySummary& summary);

}  // namespace pneuma
