#include "pneuma/common/output_file.h"
#include "pneuma/runners/loops/udp_loop.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <fstream>

#include "pneuma/common/latency_stats.h"
#include "pneuma/hardware/protocol/protocol_session.h"
#include "pneuma/hardware/protocol/rate_limiter.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/hardware/protocol/wire_protocol.h"
#include "pneuma/common/realtime_priority.h"
#include "pneuma/common/tracking_error.h"

namespace pneuma {
namespace {

// The clock the planner stamps policies with (MpcController: MonoNs).
uint64_t NowNs() { return static_cast<uint64_t>(MonoNs()); }

double Percentile(std::vector<double>& v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

// One log row per answered STATE, fixed size (no allocation while running).
struct TickRecord {
  uint32_t seq;
  uint16_t flags;
  float t, reply_us, policy_age_ms, plan_ms;
  uint32_t iterations;
  uint64_t received_ns;  // steady clock (CLOCK_MONOTONIC): lines the log up with other processes
};

nlohmann::json DropsJson(const SessionCounters& c) {
  nlohmann::json malformed = nlohmann::json::object();
  for (size_t r = 1; r < kDecodeResultCount; ++r)
    malformed[DecodeResultName(static_cast<DecodeResult>(r))] = c.malformed[r];
  return {{"malformed", malformed},         {"wrong_type", c.wrong_type},
          {"no_run", c.no_run},             {"other_peer", c.other_peer},
          {"faults_other_peer", c.faults_other_peer}, {"wrong_n_act", c.wrong_n_act}};
}

}  // namespace

nlohmann::json UdpLoopSummary::ToJson() const {
  nlohmann::json j = {{"states_answered", states_answered}, {"hellos", hellos},
          {"dropped", dropped},                 {"faults_sent", faults_sent},
          {"faults_received", faults_received}, {"safe_replies", safe_replies},
          {"late_replies", late_replies},       {"planner_failures", planner_failures},
          {"plans", plans},                     {"planner_overruns", planner_overruns},
          {"reply_us_p50", reply_us_p50},       {"reply_us_p99", reply_us_p99},
          {"reply_us_max", reply_us_max},       {"policy_lag_ms_p50", lag_ms_p50},
          {"policy_lag_ms_p99", lag_ms_p99},
          {"policy_first_use_age_ms_p50", first_use_age_ms_p50},
          {"policy_first_use_age_ms_p99", first_use_age_ms_p99},
          {"reply_scheduling", reply_scheduling},
          {"states", {{"newer", states_newer}, {"duplicate", states_duplicate}, {"older", states_older}}},
          {"past_horizon_replies", past_horizon_replies},
          {"bad_sensor_replies", bad_sensor_replies},
          {"drops", drops},
          {"oversized", oversized},
          {"hellos_rejected", hellos_rejected},
          {"bad_sensor_episodes", bad_sensor_episodes},
          {"planner_failure_episodes", planner_failure_episodes},
          {"faults",
           {{"sent", {{"1", faults_sent_by_code[1]}, {"2", faults_sent_by_code[2]}, {"4", faults_sent_by_code[4]}}},
            {"suppressed", faults_suppressed},
            {"received",
             {{"1", faults_received_by_code[1]}, {"2", faults_received_by_code[2]},
              {"3", faults_received_by_code[3]}, {"4", faults_received_by_code[4]},
              {"other", faults_received_by_code[0]}}}}}};
  // What the problem tracks: pressures per actuator, or joint angles.
  if (angle_rmse_rad.empty()) {
    j["rmse_kPa"] = rmse_kPa;
    j["max_error_kPa"] = max_error_kPa;
  } else {
    j["angle_rmse_rad"] = angle_rmse_rad;
    j["angle_max_error_rad"] = angle_max_error_rad;
  }
  return j;
}

UdpLoopSummary RunUdpController(Controller& c, const UdpLoopOptions& o) {
  UdpSocket socket(ParseUdpUrl(o.listen));
  if (o.on_bound) o.on_bound(socket.local_port(), o.on_bound_ctx);
  SessionSettings ss;
  ss.n_act = c.n_act();
  ss.rate_hz = o.rate_hz;
  ProtocolSession session(ss);
  const int n = c.n_act();
  const double period_us = 1e6 / o.rate_hz;
  // Everything the loop records is sized up front.
  const size_t capacity = static_cast<size_t>(std::max(1.0, (o.duration_s > 0 ? o.duration_s : 600) * o.rate_hz * 1.2)) + 1000;
  std::vector<double> reply_us, lag_ms, first_use_age_ms;
  reply_us.reserve(capacity);
  lag_ms.reserve(capacity);
  first_use_age_ms.reserve(capacity);
  std::vector<TickRecord> ticks;
  const int nj = c.n_joints();
  std::vector<float> tick_p, tick_u, tick_pdes, tick_th, tick_thdes;
  if (!o.log_path.empty()) {
    ticks.reserve(capacity);
    tick_p.reserve(capacity * n);
    tick_u.reserve(capacity * n);
    tick_pdes.reserve(capacity * n);
    tick_th.reserve(capacity * nj);
    tick_thdes.reserve(capacity * nj);
  }
  std::vector<TrackingError> pressure_error(n), angle_error(nj);
  std::array<double, kMaxActuators> pdes{}, th{}, th_des{};  // this tick's; joints <= actuators
  UdpLoopSummary summary;
  uint8_t in[kMaxDatagramSize], out[kMaxDatagramSize];
  double u[kMaxActuators];
  PlantSample sample;
  PeerAddress last_peer{};
  bool have_peer = false;
  uint32_t last_seq = 0;
  uint64_t started_ns = 0;
  // Planner failure episodes (FAULT 2): from the first failed plan to the
  // next good one, seen through the planner's counters.
  RateLimiter planner_faults(o.planner_fault_interval_ns);
  uint64_t seen_failures = 0, seen_successes = 0;
  bool planner_failing = false;
  FaultMessage planner_fault;
  if (!o.synchronous_planning) c.StartPlanner();
  // After the planner started: it keeps the normal policy (no inheritance).
  if (const std::string why = RaiseThreadToRealtime(o.rt_priority); !why.empty())
    fmt::print(stderr, "mpc: warning: reply thread stays {} ({}); replies can wait for a busy core. "
               "Run with CAP_SYS_NICE (or as root), or pass --rt-priority 0 to ask for none.\n",
               ThreadSchedulingName(), why);
  summary.reply_scheduling = ThreadSchedulingName();
  for (;;) {
    if (o.stop && o.stop->load()) break;
    // Duration counts plant time (lockstep drivers run faster than the wall
    // clock); a driver that stops sending ends the run 10 s of wall time later.
    if (o.duration_s > 0 && started_ns &&
        (session.plant_time() >= o.duration_s || NowNs() - started_ns > (o.duration_s + 10.0) * 1e9))
      break;
    const UdpRecvResult rr = socket.RecvFrom(in, sizeof in, 20000);
    if (rr.status == UdpStatus::kTruncated) ++summary.oversized;  // bigger than any protocol datagram
    if (rr.status != UdpStatus::kOk) continue;
    const uint64_t t_recv = NowNs();
    const SessionAction action = session.Handle(in, rr.size, rr.from, static_cast<int64_t>(t_recv));
    if (action.new_run) {
      c.Reset();
      ++summary.hellos;
      if (!started_ns) started_ns = t_recv;
    }
    if (action.fault_received) {
      ++summary.faults_received;
      const uint32_t code = session.last_fault_received().code;
      ++summary.faults_received_by_code[code >= 1 && code <= 4 ? code : 0];
    }
    if (action.reply == SessionReply::kHello) {
      const size_t len = EncodeHello(action.hello, out, sizeof out);
      if (len) socket.SendTo(out, len, action.to);
    } else if (action.reply == SessionReply::kCommand) {
      const StateMessage& st = session.latest_state();
      sample.t = session.plant_time();
      sample.received_ns = t_recv;
      sample.seq = st.header.seq;
      sample.n_act = n;
      sample.p_c = st.p_c;
      sample.p_r = st.p_r;
      for (int a = 0; a < n; ++a) {
        sample.p[a] = st.p[a];
        sample.v[a] = st.v[a];
        sample.v_dot[a] = st.v_dot[a];
      }
      sample.bad_mask = action.safe_mask;
      sample.answered = false;
      if (action.state_advanced && o.synchronous_planning) c.PlanNow(sample);
      const ReplyOutcome r = c.Reply(sample, NowNs(), u);
      CommandMessage cmd;
      cmd.header = action.command_header;
      if (r.flags & kReplySafe) cmd.header.flags |= kCommandFlagSafeValue;
      if (r.flags & kReplyPastHorizon) cmd.header.flags |= kCommandFlagPastHorizon;
      cmd.policy_age_ns = r.policy_age_ns;
      for (int a = 0; a < n; ++a) cmd.u[a] = u[a];
      const size_t len = EncodeCommand(cmd, out, sizeof out);
      if (len) socket.SendTo(out, len, action.to);
      // The asynchronous planner gets the sample once answered: it plans for
      // the next tick, from the state the command just sent will lead to.
      if (action.state_advanced && !o.synchronous_planning) {
        sample.answered = true;
        for (int a = 0; a < n; ++a) sample.u_answered[a] = u[a];
        c.Offer(sample);
      }
      const double latency_us = (NowNs() - t_recv) * 1e-3;
      ++summary.states_answered;
      if (r.flags & kReplySafe) ++summary.safe_replies;
      if (r.flags & kReplyPastHorizon) ++summary.past_horizon_replies;
      if (action.safe_mask != 0) ++summary.bad_sensor_replies;
      if (latency_us > period_us) ++summary.late_replies;
      if (reply_us.size() < reply_us.capacity()) reply_us.push_back(latency_us);
      if (r.first_use_of_policy && lag_ms.size() < lag_ms.capacity()) {
        lag_ms.push_back(r.policy_lag_ns * 1e-6);
        first_use_age_ms.push_back(r.policy_first_use_age_ns * 1e-6);
      }
      last_peer = action.to;
      have_peer = true;
      last_seq = cmd.header.seq;
      if (action.state_advanced) {
        // What each actuator and joint should be at, evaluated once per tick
        // for the metrics and the log.
        for (int a = 0; a < n; ++a) pdes[a] = c.DesiredPressure(a, sample.t);
        for (int j = 0; j < nj; ++j) c.Angle(j, sample, th[j], th_des[j]);
        if (sample.t >= o.settle_s) {
          for (int a = 0; a < n; ++a)
            if (!((sample.bad_mask >> a) & 1u)) pressure_error[a].Add((pdes[a] - sample.p[a]) * 1e-3);
          for (int j = 0; j < nj; ++j)
            if (!((sample.bad_mask >> (2 * j)) & 3u)) angle_error[j].Add(th_des[j] - th[j]);  // both muscles make the angle
        }
        if (!o.log_path.empty() && ticks.size() < ticks.capacity()) {
          const PlannerStats ps = c.planner_stats();
          ticks.push_back({sample.seq, cmd.header.flags, static_cast<float>(sample.t), static_cast<float>(latency_us),
                           static_cast<float>(r.policy_age_ns * 1e-6), static_cast<float>(ps.last_plan_s * 1e3),
                           static_cast<uint32_t>(ps.last_iterations), t_recv});
          for (int a = 0; a < n; ++a) {
            tick_p.push_back(static_cast<float>(sample.p[a] * 1e-3));
            tick_u.push_back(static_cast<float>(u[a]));
            tick_pdes.push_back(static_cast<float>(pdes[a] * 1e-3));
          }
          for (int j = 0; j < nj; ++j) {
            tick_th.push_back(static_cast<float>(th[j]));
            tick_thdes.push_back(static_cast<float>(th_des[j]));
          }
        }
      }
    }
    if (action.send_fault) {
      const size_t len = EncodeFault(action.fault, out, sizeof out);
      if (len) socket.SendTo(out, len, action.to);
      ++summary.faults_sent;
      ++summary.faults_sent_by_code[action.fault.code <= 4 ? action.fault.code : 0];
    }
    // FAULT 2 once per planner failure episode (rate-limited), to the run's
    // peer. Failures and successes between two datagrams: a success seen
    // ends the episode, so the newest outcome is assumed good.
    const PlannerStats ps = c.planner_stats();
    const uint64_t successes = ps.plans >= ps.failures ? ps.plans - ps.failures : 0;
    const bool failed = ps.failures > seen_failures, succeeded = successes > seen_successes;
    seen_failures = std::max(seen_failures, ps.failures);
    seen_successes = std::max(seen_successes, successes);
    if (failed && !planner_failing) {
      ++summary.planner_failure_episodes;
      if (session.in_run() && planner_faults.Allow(static_cast<int64_t>(t_recv))) {
        planner_fault = MakeFault(kFaultPlannerFailure, session.latest_state().header.seq,
                                  static_cast<uint16_t>(n), session.latest_state().header.t_ns,
                                  "planner failure: the last good policy is used until its horizon, then safe values");
        const size_t len = EncodeFault(planner_fault, out, sizeof out);
        if (len) socket.SendTo(out, len, session.peer());
        ++summary.faults_sent;
        ++summary.faults_sent_by_code[2];
      } else {
        ++summary.faults_suppressed;
      }
    }
    if (failed) planner_failing = true;
    if (succeeded) planner_failing = false;
  }
  c.StopPlanner();
  // Shutdown: one last COMMAND with every valve at its safe value.
  if (have_peer) {
    CommandMessage cmd;
    cmd.header.type = MessageType::kCommand;
    cmd.header.seq = last_seq;
    cmd.header.n_act = static_cast<uint16_t>(n);
    cmd.header.flags = kCommandFlagSafeValue;
    for (int a = 0; a < n; ++a) cmd.u[a] = c.u_safe();
    const size_t len = EncodeCommand(cmd, out, sizeof out);
    if (len) socket.SendTo(out, len, last_peer);
  }
  const PlannerStats ps = c.planner_stats();
  summary.plans = ps.plans;
  summary.planner_failures = ps.failures;
  summary.planner_overruns = ps.overruns;
  const SessionCounters& sc = session.counters();
  summary.dropped = sc.Dropped() + summary.oversized;
  summary.drops = DropsJson(sc);
  summary.states_newer = sc.states_newer;
  summary.states_duplicate = sc.states_duplicate;
  summary.states_older = sc.states_older;
  summary.hellos_rejected = sc.hellos_rejected;
  summary.bad_sensor_episodes = sc.bad_sensor_episodes;
  summary.faults_suppressed +=
      sc.protocol_faults_suppressed + sc.hello_faults_suppressed + sc.bad_sensor_faults_suppressed;
  summary.reply_us_p50 = Percentile(reply_us, 0.5);
  summary.reply_us_p99 = Percentile(reply_us, 0.99);
  summary.reply_us_max = reply_us.empty() ? 0 : reply_us.back();
  summary.lag_ms_p50 = Percentile(lag_ms, 0.5);
  summary.lag_ms_p99 = Percentile(lag_ms, 0.99);
  summary.first_use_age_ms_p50 = Percentile(first_use_age_ms, 0.5);
  summary.first_use_age_ms_p99 = Percentile(first_use_age_ms, 0.99);
  for (const TrackingError& e : pressure_error) {
    summary.rmse_kPa.push_back(e.Rmse());
    summary.max_error_kPa.push_back(e.max_abs);
  }
  for (const TrackingError& e : angle_error) {
    summary.angle_rmse_rad.push_back(e.Rmse());
    summary.angle_max_error_rad.push_back(e.max_abs);
  }
  if (!o.log_path.empty()) {
    OutputFile log(o.log_path, o.force);
    for (size_t i = 0; i < ticks.size(); ++i) {
      const TickRecord& tr = ticks[i];
      nlohmann::json j = {{"seq", tr.seq},           {"t", tr.t},
                          {"reply_us", tr.reply_us}, {"policy_age_ms", tr.policy_age_ms},
                          {"plan_ms", tr.plan_ms},   {"iterations", tr.iterations},
                          {"flags", tr.flags},       {"mono_ns", tr.received_ns}};
      std::vector<float> p(tick_p.begin() + i * n, tick_p.begin() + (i + 1) * n);
      std::vector<float> uu(tick_u.begin() + i * n, tick_u.begin() + (i + 1) * n);
      std::vector<float> pd(tick_pdes.begin() + i * n, tick_pdes.begin() + (i + 1) * n);
      j["p_kPa"] = p;
      j["u"] = uu;
      j["pdes_kPa"] = pd;  // NaN (null) where the problem tracks an angle
      if (nj > 0) {
        j["th_rad"] = std::vector<float>(tick_th.begin() + i * nj, tick_th.begin() + (i + 1) * nj);
        j["thdes_rad"] = std::vector<float>(tick_thdes.begin() + i * nj, tick_thdes.begin() + (i + 1) * nj);
      }
      log.Write(j.dump() + "\n");
    }
    log.Commit();
  }
  return summary;
}

}  // namespace pneuma
