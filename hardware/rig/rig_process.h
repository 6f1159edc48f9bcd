#pragma once
// The simulated rig as a separate process: the DRIVER end of the wire
// protocol (docs/wire-protocol.md) over UDP, with the SimRig plant behind it.
//
// Run: bind (default 127.0.0.1, ephemeral port), send HELLO (rate_hz, n_act)
// to the controller every hello_interval_s until the HELLO reply (FAULT 4 in
// reply: n_act mismatch, exit 2; no reply within hello_timeout_s: exit 3).
// Then each tick k: send STATE seq k (t_ns = plant clock in lockstep,
// CLOCK_MONOTONIC in real time; flags: bit 0 safe mode, bit 1 stale), take
// the COMMAND answering seq k (real time: until the next tick's absolute
// deadline, slept with clock_nanosleep TIMER_ABSTIME, and applied to the
// plant at its arrival time; lockstep: until it arrives or tick_timeout_s
// passes, applied at the tick start), clamp it to the valve range, and close
// the tick with the watchdog (3 ticks without a valid COMMAND: every valve to
// the safe value, FAULT 3 once per trip and at most once per
// watchdog_fault_interval_s, the rest counted; the next valid COMMAND ends it).
// COMMANDs answering an older seq are late (counted, not applied). Malformed
// datagrams are counted and ignored; controller FAULTs are logged on stderr.
// Reconnect (spec "Run lease, reconnect and shutdown"): a FAULT 5 (busy)
// while opening retries HELLO every 0.25 s until hello_timeout_s; in the
// run, FAULT 4 "STATE before HELLO" or 20 ticks without a valid COMMAND (late
// ones count: they show the controller still holds the run) make
// the rig re-send HELLO at most every 0.5 s (ticking on, in safe mode once
// the watchdog fires) until a reply re-opens the run, so a controller
// restarted on the same port picks it up. FAULT 6 (shutdown) ends a lockstep
// run (exit 0); a real-time rig keeps its safe state and reconnect loop.
// The end (tick / duration limit, SIGINT / SIGTERM, or the stop flag) vents
// every valve: the last log row has u = safe value. The tick loop does not
// allocate. In real time the plant advances exactly one tick per deadline;
// an overrun delays the next STATE (it shows in the jitter) but no tick is
// skipped, so plant time can fall behind the wall clock.
#include <array>
#include <atomic>
#include <cstdint>
#include <string>

#include "pneuma/hardware/sim/rig_config.h"
#include "pneuma/hardware/protocol/watchdog.h"
#include "pneuma/hardware/protocol/wire_protocol.h"

namespace pneuma {

struct RigOptions {
  std::string controller;                   ///< udp://HOST:PORT of the controller (required)
  std::string bind = "udp://127.0.0.1:0";   ///< the rig's own socket (port 0: ephemeral)
  RigConfig config;                         ///< plant, n_act, rate_hz, seed
  bool lockstep = false;                    ///< wait for each COMMAND (plant clock) instead of real time
  double duration_s = 0.0;                  ///< stop after this much plant time [s] (0: no limit)
  std::int64_t ticks = 0;                   ///< stop after this many ticks (0: no limit); the first limit wins
  std::string log_dir;                      ///< per-actuator CSV logs here (empty: none)
  std::string summary_path;                 ///< the summary as JSON here (empty: none)
  std::string key_file;                     ///< authenticate the link with this key (empty: no key)
  bool force = false;                       ///< the log and summary may replace regular files
  double hello_interval_s = 0.5;            ///< HELLO retry period, and the reconnect limit [s]
  double hello_timeout_s = 10.0;            ///< give up waiting for the HELLO reply [s]
  double tick_timeout_s = 1.0;              ///< lockstep: wait for a COMMAND at most this long per tick [s]
  WatchdogSettings watchdog;                ///< trip after 3 ticks, safe value -1 V
  double watchdog_fault_interval_s = 1.0;   ///< FAULT 3 at most once per this [s]; trips beyond are counted
  bool install_signal_handlers = true;      ///< SIGINT / SIGTERM end the run (restored on return)
  const std::atomic<bool>* stop = nullptr;  ///< optional external stop request (tests, embedding)
  bool quiet = false;                       ///< no start line and no summary on stderr
};

/// Exit codes of RunRig.
inline constexpr int kRigExitOk = 0;
inline constexpr int kRigExitRuntimeError = 1;  ///< socket, log or plant setup failed
inline constexpr int kRigExitBadInput = 2;      ///< bad options or key file, or the controller's n_act differs (FAULT 4)
inline constexpr int kRigExitNoController = 3;  ///< no HELLO reply within hello_timeout_s

struct RigSummary {
  bool lockstep = false;
  int n_act = 0;
  double rate_hz = 0.0;
  std::uint64_t hellos_sent = 0;
  std::uint64_t ticks = 0;               ///< ticks completed (STATE sent, plant advanced)
  std::uint64_t states_sent = 0;
  std::uint64_t commands_in_time = 0;    ///< valid COMMANDs answering the tick's STATE in time
  std::uint64_t missed_ticks = 0;        ///< ticks closed without a valid COMMAND
  std::uint64_t late_commands = 0;       ///< COMMANDs answering an older STATE
  std::uint64_t duplicate_commands = 0;  ///< a second COMMAND for the same STATE
  std::uint64_t clamped_commands = 0;    ///< single u values outside the valve range
  std::uint64_t watchdog_trips = 0;
  std::uint64_t watchdog_faults_sent = 0;
  std::uint64_t watchdog_faults_suppressed = 0;  ///< trips whose FAULT 3 the rate limit held back
  std::uint64_t vented_ticks = 0;        ///< ticks the watchdog applied the safe value to every valve
  std::uint64_t controller_faults = 0;                   ///< FAULTs received
  std::array<std::uint64_t, 7> controller_faults_by_code{};  ///< [1..6] by code, [0] unknown codes
  std::uint64_t reconnects = 0;          ///< runs re-opened by a HELLO reply after a reconnect
  bool shutdown_received = false;        ///< FAULT 6 arrived (a lockstep run ended on it)
  std::uint64_t decode_errors = 0;       ///< malformed datagrams (any Decode* failure, or oversized)
  std::uint64_t unauthenticated = 0;     ///< with a key: datagrams without a valid tag (in decode_errors)
  std::array<std::uint64_t, kDecodeResultCount> decode_errors_by_reason{};  ///< by DecodeResult
  std::uint64_t oversized = 0;           ///< datagrams larger than any protocol message (in decode_errors)
  std::uint64_t wrong_type = 0;          ///< well formed, not a type the driver takes
  std::uint64_t wrong_n_act = 0;         ///< COMMAND / FAULT with another n_act
  std::uint64_t other_peer = 0;          ///< datagrams from a source other than the controller
  std::uint64_t send_errors = 0;
  std::uint64_t integration_failures = 0;
  std::uint64_t log_rows = 0;            ///< rows per actuator file (ticks + 1: the final vent row)
  bool jitter_measured = false;          ///< real time only
  double jitter_p50_us = 0, jitter_p99_us = 0, jitter_max_us = 0;  ///< STATE send lateness [us]
  double plant_p50_us = 0, plant_p99_us = 0, plant_max_us = 0;     ///< plant Advance wall time [us]
  double wall_s = 0.0;                   ///< wall time of the tick loop [s]
  double ticks_per_s = 0.0;              ///< ticks / wall_s
  bool stopped_by_signal = false;
  std::string bound;                     ///< the rig's address, udp://A.B.C.D:PORT
};

/// Runs the rig until a limit, a signal or the stop flag. Never throws:
/// errors are printed on stderr and returned as kRigExit* codes. When
/// summary is not null it receives the run's figures (also on errors after
/// the start).
int RunRig(const RigOptions& options, RigSummary* summary = nullptr);

/// The summary as one JSON object.
std::string RigSummaryJson(const RigSummary& summary);

}  // namespace pneuma
