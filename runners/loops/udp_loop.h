#pragma once
// The controller's side of the wire protocol over UDP: answer every STATE at
// once from the current policy, feed the planner, keep the valves safe.
#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pneuma/runners/control/controller.h"
#include "pneuma/runners/control/streamed_reference.h"
#include "pneuma/runners/loops/stream_metrics.h"

namespace pneuma {

struct UdpLoopOptions {
  std::string listen = "udp://127.0.0.1:0";
  double duration_s = 0;        ///< plant time [s]; 0: until stopped (SIGINT/SIGTERM or `stop`)
  double rate_hz = 200;         ///< announced in HELLO replies; deadline for reply latency
  /// The planner's tick, the problem's dt [s]: a HELLO at another rate than
  /// 1 / tick_s is refused with FAULT 4 saying how to fix it (one tick:
  /// plan-ahead, warm-start shift and overrun counts use dt). 0: any rate.
  double tick_s = 0;
  /// Authenticate the link with this key (hardware/key_file.h; empty: no
  /// key). A bad key file throws std::invalid_argument naming it.
  std::string key_file;
  /// The reference endpoint (docs/reference-channel.md), "udp://A.B.C.D:PORT"
  /// already past the bind rule; empty: none. The key applies to it too.
  std::string reference;
  TorqueMapping joint;  ///< torque mode's joint geometry (the problem's joint model)
  void (*on_reference_bound)(int port, void* ctx) = nullptr;  ///< with on_bound_ctx
  double settle_s = 0.25;       ///< tracking metrics skip the run's first settle_s of plant time
  std::string log_path;         ///< per-tick JSONL log, LOG.partial while running (tick_log.h)
  bool force = false;           ///< the log may replace a regular file
  bool synchronous_planning = false;  ///< plan inline before replying (lockstep rigs)
  const std::atomic<bool>* stop = nullptr;
  /// SCHED_FIFO priority of the reply thread (the caller's), 1..99; 0 keeps
  /// the normal policy. Refused (no privilege): a warning, the loop runs on.
  int rt_priority = 0;
  /// Minimum gap between two FAULT 2 (planner failure) messages [ns].
  int64_t planner_fault_interval_ns = 1000000000;
  /// Called once bound, with the actual port (tests bind port 0).
  void (*on_bound)(int port, void* ctx) = nullptr;
  void* on_bound_ctx = nullptr;
};

struct UdpLoopSummary {
  uint64_t states_answered = 0, hellos = 0, dropped = 0, faults_sent = 0, faults_received = 0;
  uint64_t safe_replies = 0, late_replies = 0, planner_failures = 0, plans = 0, planner_overruns = 0;
  // Every fault the controller saw, by kind (ToJson: "drops" and "faults").
  uint64_t states_newer = 0, states_duplicate = 0, states_older = 0;
  uint64_t past_horizon_replies = 0;   ///< the policy ran out: safe values, flag bit 1
  uint64_t bad_sensor_replies = 0;     ///< replies with at least one actuator vented for bad sensors
  uint64_t oversized = 0;              ///< datagrams larger than any protocol message (dropped)
  uint64_t log_rows = 0;               ///< rows in --log
  uint64_t log_rows_dropped = 0;       ///< rows lost because the log's writer fell 10 s behind
  uint64_t hellos_rejected = 0;       ///< wrong n_act or rate (FAULT 4)
  uint64_t hellos_wrong_rate = 0;     ///< ... of which the rate is not 1 / tick_s
  uint64_t hellos_busy = 0;           ///< another peer's HELLO during a live run (FAULT 5)
  uint64_t unauthenticated = 0;       ///< with a key: datagrams without a valid tag (dropped)
  uint64_t bad_sensor_episodes = 0;
  uint64_t planner_failure_episodes = 0;  ///< from a failed plan to the next good one
  std::array<uint64_t, 7> faults_received_by_code{};  ///< [1..6]; [0] other codes
  std::array<uint64_t, 7> faults_sent_by_code{};      ///< [1] FAULT 1, [2] 2, [4] 4, [5] busy, [6] shutdown
  uint64_t faults_suppressed = 0;      ///< held back by the rate limits (every kind)
  nlohmann::json drops = nlohmann::json::object();  ///< the session's drop counters by reason
  double reply_us_p50 = 0, reply_us_p99 = 0, reply_us_max = 0;
  double lag_ms_p50 = 0, lag_ms_p99 = 0;  ///< policy lag: state received -> policy published
  double first_use_age_ms_p50 = 0, first_use_age_ms_p99 = 0;  ///< state received -> first reply using it
  std::string reply_scheduling;  ///< the reply thread's policy, e.g. "SCHED_FIFO 20"
  std::vector<double> rmse_kPa, max_error_kPa;  ///< per actuator (pressure-tracking problems)
  std::vector<double> angle_rmse_rad, angle_max_error_rad;  ///< per joint (the joint problem)
  /// The reference endpoint's counters (when enabled): ToJson "reference".
  bool reference_enabled = false;
  uint64_t references_accepted = 0, references_refused = 0, references_repeated = 0, references_busy = 0;
  uint64_t references_dropped = 0, references_unauthenticated = 0, commanders = 0, reference_prefix_cuts = 0;
  uint64_t target_change_plans = 0;  ///< plans made at once on a target change (MPC)
  StreamTrackingSummary stream;  ///< reaction latency, joint torques (ToJson "reference")
  nlohmann::json ToJson() const;
};

/// Runs until the duration elapses (counted from the first HELLO) or stop is
/// set. On exit the run's peer gets one more COMMAND with every valve safe,
/// then FAULT 6 (shutdown).
UdpLoopSummary RunUdpController(Controller& controller, const UdpLoopOptions& options);

}  // namespace pneuma
