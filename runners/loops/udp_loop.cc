#include "pneuma/runners/loops/udp_loop.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <stdexcept>

#include "pneuma/common/latency_stats.h"
#include "pneuma/hardware/protocol/protocol_session.h"
#include "pneuma/hardware/protocol/rate_limiter.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/hardware/protocol/wire_protocol.h"
#include "pneuma/common/quantile.h"
#include "pneuma/common/realtime_priority.h"
#include "pneuma/common/status_line.h"
#include "pneuma/common/tracking_error.h"
#include "pneuma/hardware/protocol/key_file.h"
#include "pneuma/runners/loops/reference_endpoint.h"
#include "pneuma/runners/loops/tick_log.h"

namespace pneuma {
namespace {

// The clock the planner stamps policies with (MpcController: MonoNs).
uint64_t NowNs() { return static_cast<uint64_t>(MonoNs()); }

double Percentile(std::vector<double>& v, double q) { return QuantileInPlace(v, q); }

nlohmann::json DropsJson(const SessionCounters& c) {
  nlohmann::json malformed = nlohmann::json::object();
  for (size_t r = 1; r < kDecodeResultCount; ++r)
    malformed[DecodeResultName(static_cast<DecodeResult>(r))] = c.malformed[r];
  return {{"malformed", malformed},         {"wrong_type", c.wrong_type},
          {"no_run", c.no_run},             {"other_peer", c.other_peer},
          {"faults_other_peer", c.faults_other_peer}, {"wrong_n_act", c.wrong_n_act},
          {"implausible_seq", c.implausible_seq}, {"implausible_time", c.implausible_time},
          {"unauthenticated", c.unauthenticated}, {"replayed_hellos", c.replayed_hellos}};
}

int FaultSlot(uint32_t code) { return code >= 1 && code <= 6 ? static_cast<int>(code) : 0; }

// The controller's half of the wire protocol over one socket, in named
// steps; Run is the loop that strings them together.
class UdpControllerLoop {
 public:
  UdpControllerLoop(Controller& c, const UdpLoopOptions& o);
  UdpLoopSummary Run();

 private:
  void ReserveRecords();
  void StartPlanning();
  bool Finished() const;
  void HandleDatagram(size_t size, PeerAddress from, uint64_t t_recv);
  void NoteSessionEvents(const SessionAction& a, uint64_t t_recv);
  void AnswerState(const SessionAction& a, uint64_t t_recv);
  void FillSample(const SessionAction& a, uint64_t t_recv);
  void Record(const SessionAction& a, const ReplyOutcome& r, uint16_t flags, double latency_us, uint64_t t_recv);
  void ReportPlannerFailures(uint64_t now);
  void PrintStatus(uint64_t now);
  void SendFault(const FaultMessage& fault, PeerAddress to);
  void Send(size_t len, PeerAddress to);
  void Shutdown();
  void PublishRunClock();
  void Summarize();
  void CommitLog();

  const AuthKey* key() const { return has_key_ ? &key_ : nullptr; }

  Controller& c_;
  const UdpLoopOptions& o_;
  AuthKey key_;
  bool has_key_;
  UdpSocket socket_;
  ProtocolSession session_;
  // The reference channel, when enabled: the stream the controller tracks,
  // the run as the reference thread may read it, and that thread's endpoint.
  std::unique_ptr<ReferenceStream> stream_;
  RunClock run_clock_;
  std::unique_ptr<ReferenceEndpoint> reference_;
  std::unique_ptr<StreamMetrics> stream_metrics_;
  const int n_, nj_;
  const double period_us_;
  UdpLoopSummary summary_;
  // Everything the loop records is sized up front (ReserveRecords).
  std::vector<double> reply_us_, lag_ms_, first_use_age_ms_;
  std::unique_ptr<TickLog> log_;  // written while the run goes on (tick_log.h)
  std::vector<TrackingError> pressure_error_, angle_error_;
  std::array<double, kMaxActuators> pdes_{}, th_{}, th_des_{};  // this tick's; joints <= actuators
  uint8_t in_[kMaxWireDatagramSize], out_[kMaxWireDatagramSize];
  double u_[kMaxActuators];
  PlantSample sample_;
  uint64_t started_ns_ = 0;
  // Planner failure episodes (FAULT 2): from the first failed plan to the
  // next good one, seen through the planner's counters.
  StatusLine status_;
  RateLimiter planner_faults_;
  uint64_t seen_failures_ = 0, seen_successes_ = 0;
  bool planner_failing_ = false;
  FaultMessage planner_fault_;
};

SessionSettings LoopSession(const Controller& c, const UdpLoopOptions& o, const AuthKey* key) {
  SessionSettings ss;
  ss.n_act = c.n_act();
  ss.rate_hz = o.rate_hz;
  ss.tick_s = o.tick_s;
  ss.key = key;
  return ss;
}

UdpControllerLoop::UdpControllerLoop(Controller& c, const UdpLoopOptions& o)
    : c_(c),
      o_(o),
      key_(o.key_file.empty() ? AuthKey{} : LoadKeyFile(o.key_file)),
      has_key_(!o.key_file.empty()),
      socket_(ParseUdpUrl(o.listen)),
      session_(LoopSession(c, o, key())),
      n_(c.n_act()),
      nj_(c.n_joints()),
      period_us_(1e6 / o.rate_hz),
      pressure_error_(static_cast<size_t>(c.n_act())),
      angle_error_(static_cast<size_t>(c.n_joints())),
      planner_faults_(o.planner_fault_interval_ns) {
  if (!o.reference.empty()) {
    if (const std::string why = c.StreamRefusal(); !why.empty()) throw std::invalid_argument("--reference: " + why);
    stream_ = std::make_unique<ReferenceStream>(n_, o.joint);
    c.UseStream(stream_.get());
    reference_ = std::make_unique<ReferenceEndpoint>(ParseUdpUrl(o.reference), n_, key(), *stream_, run_clock_);
  }
  if (o.on_bound) o.on_bound(socket_.local_port(), o.on_bound_ctx);
  if (reference_ && o.on_reference_bound) o.on_reference_bound(reference_->port(), o.on_bound_ctx);
  ReserveRecords();
}

void UdpControllerLoop::ReserveRecords() {
  const size_t capacity =
      static_cast<size_t>(std::max(1.0, (o_.duration_s > 0 ? o_.duration_s : 600) * o_.rate_hz * 1.2)) + 1000;
  reply_us_.reserve(capacity);
  lag_ms_.reserve(capacity);
  first_use_age_ms_.reserve(capacity);
  if (stream_) stream_metrics_ = std::make_unique<StreamMetrics>(*stream_, o_.joint, n_, capacity);
  // The ring holds 10 s of rows: the writer drains it every second.
  if (!o_.log_path.empty())
    log_ = std::make_unique<TickLog>(o_.log_path, o_.force, n_, nj_,
                                     static_cast<size_t>(std::max(1.0, 10.0 * o_.rate_hz)) + 64);
}

void UdpControllerLoop::StartPlanning() {
  if (!o_.synchronous_planning) c_.StartPlanner();
  // After the planner started: it keeps the normal policy (no inheritance).
  if (const std::string why = RaiseThreadToRealtime(o_.rt_priority); !why.empty())
    fmt::print(stderr, "mpc: warning: reply thread stays {} ({}); replies can wait for a busy core. "
               "Run with CAP_SYS_NICE (or as root), or pass --rt-priority 0 to ask for none.\n",
               ThreadSchedulingName(), why);
  summary_.reply_scheduling = ThreadSchedulingName();
}

// Duration counts plant time (lockstep drivers run faster than the wall
// clock); a driver that stops sending ends the run 10 s of wall time later.
bool UdpControllerLoop::Finished() const {
  if (o_.stop && o_.stop->load()) return true;
  return o_.duration_s > 0 && started_ns_ &&
         (session_.plant_time() >= o_.duration_s || NowNs() - started_ns_ > (o_.duration_s + 10.0) * 1e9);
}

UdpLoopSummary UdpControllerLoop::Run() {
  StartPlanning();
  if (reference_) reference_->Start();
  while (!Finished()) {
    const UdpRecvResult rr = socket_.RecvFrom(in_, sizeof in_, 20000);
    if (rr.status == UdpStatus::kTruncated) ++summary_.oversized;  // bigger than any protocol datagram
    if (rr.status == UdpStatus::kOk) HandleDatagram(rr.size, rr.from, NowNs());
    PrintStatus(NowNs());
  }
  c_.StopPlanner();
  if (reference_) reference_->Stop();
  Shutdown();
  Summarize();
  CommitLog();
  return summary_;
}

// On a terminal, every few seconds: plant time, ticks, late replies and the
// tracking error so far (mean RMSE over actuators, or over joints in rad).
void UdpControllerLoop::PrintStatus(uint64_t now) {
  if (!status_.Due(static_cast<int64_t>(now))) return;
  const double rmse = OverChannels(nj_ > 0 ? angle_error_ : pressure_error_).mean;
  if (o_.duration_s > 0)
    fmt::print(stderr, "mpc: t {:.1f} of {:g} s, ", session_.plant_time(), o_.duration_s);
  else
    fmt::print(stderr, "mpc: t {:.1f} s, ", session_.plant_time());
  fmt::print(stderr, "{} states answered, {} late, {} safe, RMSE {:.4g} {}\n", summary_.states_answered,
             summary_.late_replies, summary_.safe_replies, rmse, nj_ > 0 ? "rad" : "kPa");
}

void UdpControllerLoop::HandleDatagram(size_t size, PeerAddress from, uint64_t t_recv) {
  const SessionAction action = session_.Handle(in_, size, from, static_cast<int64_t>(t_recv));
  NoteSessionEvents(action, t_recv);
  if (action.reply == SessionReply::kHello) {
    Send(EncodeHello(action.hello, out_, sizeof out_, key()), action.to);
  } else if (action.reply == SessionReply::kCommand) {
    AnswerState(action, t_recv);
  }
  if (action.send_fault) {
    SendFault(action.fault, action.to);
  }
  if (reference_ && (action.state_advanced || action.new_run)) PublishRunClock();
  ReportPlannerFailures(t_recv);
}

// After the reply: what the reference thread resolves "now" and clamps
// torque targets with (plain atomics, never a lock on the reply path).
void UdpControllerLoop::PublishRunClock() {
  run_clock_.plant_time.store(session_.plant_time());
  run_clock_.in_run.store(session_.in_run());
  if (!session_.has_state()) return;
  run_clock_.p_c.store(session_.latest_state().p_c);
  run_clock_.p_r.store(session_.latest_state().p_r);
  run_clock_.has_state.store(true);
}

void UdpControllerLoop::NoteSessionEvents(const SessionAction& a, uint64_t t_recv) {
  if (a.new_run) {
    c_.Reset();
    ++summary_.hellos;
    if (!started_ns_) started_ns_ = t_recv;
  }
  if (a.fault_received) {
    ++summary_.faults_received;
    ++summary_.faults_received_by_code[FaultSlot(session_.last_fault_received().code)];
  }
}

void UdpControllerLoop::FillSample(const SessionAction& a, uint64_t t_recv) {
  const StateMessage& st = session_.latest_state();
  sample_.t = session_.plant_time();
  sample_.received_ns = t_recv;
  sample_.seq = st.header.seq;
  sample_.n_act = n_;
  sample_.p_c = st.p_c;
  sample_.p_r = st.p_r;
  for (int i = 0; i < n_; ++i) {
    sample_.p[i] = st.p[i];
    sample_.v[i] = st.v[i];
    sample_.v_dot[i] = st.v_dot[i];
  }
  sample_.bad_mask = a.safe_mask;
  sample_.answered = false;
}

// The reply path: the command for the newest accepted state, from the
// current policy, sent at once; the planner gets the sample afterwards.
void UdpControllerLoop::AnswerState(const SessionAction& a, uint64_t t_recv) {
  FillSample(a, t_recv);
  if (a.state_advanced && o_.synchronous_planning) c_.PlanNow(sample_);
  const ReplyOutcome r = c_.Reply(sample_, NowNs(), u_);
  CommandMessage cmd;
  cmd.header = a.command_header;
  if (r.flags & kReplySafe) cmd.header.flags |= kCommandFlagSafeValue;
  if (r.flags & kReplyPastHorizon) cmd.header.flags |= kCommandFlagPastHorizon;
  cmd.policy_age_ns = r.policy_age_ns;
  for (int i = 0; i < n_; ++i) cmd.u[i] = u_[i];
  Send(EncodeCommand(cmd, out_, sizeof out_, key()), a.to);
  // The asynchronous planner gets the sample once answered: it plans for
  // the next tick, from the state the command just sent will lead to.
  if (a.state_advanced && !o_.synchronous_planning) {
    sample_.answered = true;
    for (int i = 0; i < n_; ++i) sample_.u_answered[i] = u_[i];
    c_.Offer(sample_);
  }
  Record(a, r, cmd.header.flags, (NowNs() - t_recv) * 1e-3, t_recv);
}

// Counters, latency, tracking metrics and the tick log of one reply.
void UdpControllerLoop::Record(const SessionAction& a, const ReplyOutcome& r, uint16_t flags, double latency_us,
                               uint64_t t_recv) {
  ++summary_.states_answered;
  if (r.flags & kReplySafe) ++summary_.safe_replies;
  if (r.flags & kReplyPastHorizon) ++summary_.past_horizon_replies;
  if (a.safe_mask != 0) ++summary_.bad_sensor_replies;
  if (latency_us > period_us_) ++summary_.late_replies;
  if (reply_us_.size() < reply_us_.capacity()) reply_us_.push_back(latency_us);
  if (r.first_use_of_policy && lag_ms_.size() < lag_ms_.capacity()) {
    lag_ms_.push_back(r.policy_lag_ns * 1e-6);
    first_use_age_ms_.push_back(r.policy_first_use_age_ns * 1e-6);
  }
  if (stream_metrics_) stream_metrics_->OnReply(r.reference_stamp, static_cast<int64_t>(NowNs()));
  if (!a.state_advanced) return;
  // What each actuator and joint should be at, evaluated once per tick for
  // the metrics and the log.
  const PlantSample& s = sample_;
  for (int i = 0; i < n_; ++i) pdes_[i] = c_.DesiredPressure(i, s.t);
  for (int j = 0; j < nj_; ++j) c_.Angle(j, s, th_[j], th_des_[j]);
  if (s.t >= o_.settle_s) {
    for (int i = 0; i < n_; ++i)
      if (!((s.bad_mask >> i) & 1u)) pressure_error_[i].Add((pdes_[i] - s.p[i]) * 1e-3);
    for (int j = 0; j < nj_; ++j)
      if (!((s.bad_mask >> (2 * j)) & 3u)) angle_error_[j].Add(th_des_[j] - th_[j]);  // both muscles make the angle
    if (stream_metrics_) stream_metrics_->OnTick(s.p.data(), pdes_.data(), s.bad_mask);
  }
  if (!log_) return;
  const PlannerStats ps = c_.planner_stats();
  log_->Push({s.seq, flags, static_cast<float>(s.t), static_cast<float>(latency_us),
              static_cast<float>(r.policy_age_ns * 1e-6), static_cast<float>(ps.last_plan_s * 1e3),
              static_cast<uint32_t>(ps.last_iterations), t_recv},
             {s.p.data(), u_, pdes_.data(), th_.data(), th_des_.data()});
}

// FAULT 2 once per planner failure episode (rate-limited), to the run's
// peer. Failures and successes between two datagrams: a success seen ends
// the episode, so the newest outcome is assumed good.
void UdpControllerLoop::ReportPlannerFailures(uint64_t now) {
  const PlannerStats ps = c_.planner_stats();
  const uint64_t successes = ps.plans >= ps.failures ? ps.plans - ps.failures : 0;
  const bool failed = ps.failures > seen_failures_, succeeded = successes > seen_successes_;
  seen_failures_ = std::max(seen_failures_, ps.failures);
  seen_successes_ = std::max(seen_successes_, successes);
  if (failed && !planner_failing_) {
    ++summary_.planner_failure_episodes;
    if (session_.in_run() && planner_faults_.Allow(static_cast<int64_t>(now))) {
      planner_fault_ = MakeFault(kFaultPlannerFailure, session_.latest_state().header.seq,
                                 static_cast<uint16_t>(n_), session_.latest_state().header.t_ns,
                                 "planner failure: the last good policy is used until its horizon, then safe values");
      SendFault(planner_fault_, session_.peer());
    } else {
      ++summary_.faults_suppressed;
    }
  }
  if (failed) planner_failing_ = true;
  if (succeeded) planner_failing_ = false;
}

void UdpControllerLoop::SendFault(const FaultMessage& fault, PeerAddress to) {
  Send(EncodeFault(fault, out_, sizeof out_, key()), to);
  ++summary_.faults_sent;
  ++summary_.faults_sent_by_code[FaultSlot(fault.code)];
}

void UdpControllerLoop::Send(size_t len, PeerAddress to) {
  if (len) socket_.SendTo(out_, len, to);
}

// Spec "shutdown": one last COMMAND with every valve at its safe value, then
// FAULT 6, so a lockstep driver ends its run and a real-time one knows.
void UdpControllerLoop::Shutdown() {
  const bool by_signal = o_.stop && o_.stop->load();
  if (reference_) reference_->SendShutdown("shutdown: the controller has stopped");
  if (!session_.in_run()) return;
  CommandMessage cmd;
  cmd.header = session_.ShutdownCommandHeader();
  for (int i = 0; i < n_; ++i) cmd.u[i] = c_.u_safe();
  Send(EncodeCommand(cmd, out_, sizeof out_, key()), session_.peer());
  SendFault(session_.ShutdownFault(by_signal ? "shutdown: the controller was stopped (signal)"
                                             : "shutdown: the controller's duration ended"),
            session_.peer());
}

void UdpControllerLoop::Summarize() {
  UdpLoopSummary& s = summary_;
  const PlannerStats ps = c_.planner_stats();
  s.plans = ps.plans;
  s.planner_failures = ps.failures;
  s.planner_overruns = ps.overruns;
  const SessionCounters& sc = session_.counters();
  s.dropped = sc.Dropped() + s.oversized;
  s.drops = DropsJson(sc);
  s.states_newer = sc.states_newer;
  s.states_duplicate = sc.states_duplicate;
  s.states_older = sc.states_older;
  s.hellos_rejected = sc.hellos_rejected;
  s.hellos_wrong_rate = sc.hellos_wrong_rate;
  s.hellos_busy = sc.hellos_busy;
  s.unauthenticated = sc.unauthenticated;
  s.bad_sensor_episodes = sc.bad_sensor_episodes;
  s.faults_suppressed += sc.protocol_faults_suppressed + sc.hello_faults_suppressed +
                         sc.bad_sensor_faults_suppressed + sc.busy_faults_suppressed;
  s.reply_us_p50 = Percentile(reply_us_, 0.5);
  s.reply_us_p99 = Percentile(reply_us_, 0.99);
  s.reply_us_max = reply_us_.empty() ? 0 : *std::max_element(reply_us_.begin(), reply_us_.end());
  s.lag_ms_p50 = Percentile(lag_ms_, 0.5);
  s.lag_ms_p99 = Percentile(lag_ms_, 0.99);
  s.first_use_age_ms_p50 = Percentile(first_use_age_ms_, 0.5);
  s.first_use_age_ms_p99 = Percentile(first_use_age_ms_, 0.99);
  for (const TrackingError& e : pressure_error_) {
    s.rmse_kPa.push_back(e.Rmse());
    s.max_error_kPa.push_back(e.max_abs);
  }
  for (const TrackingError& e : angle_error_) {
    s.angle_rmse_rad.push_back(e.Rmse());
    s.angle_max_error_rad.push_back(e.max_abs);
  }
  if (!reference_) return;
  const ReferenceCounters& rc = reference_->counters();
  s.reference_enabled = true;
  s.references_accepted = rc.accepted;
  s.references_refused = rc.Refused();
  s.references_busy = rc.busy;
  s.references_repeated = rc.repeated;
  s.references_dropped = rc.Dropped();
  s.references_unauthenticated = rc.unauthenticated;
  s.commanders = rc.commanders;
  s.reference_prefix_cuts = stream_->prefix_cuts();
  s.stream = stream_metrics_->Summarize();
  s.target_change_plans = ps.target_change_plans;
}

void UdpControllerLoop::CommitLog() {
  if (!log_) return;
  log_->Commit();
  summary_.log_rows = log_->rows_written();
  summary_.log_rows_dropped = log_->rows_dropped();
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
          {"log_rows", log_rows},
          {"log_rows_dropped", log_rows_dropped},
          {"bad_sensor_replies", bad_sensor_replies},
          {"drops", drops},
          {"oversized", oversized},
          {"hellos_rejected", hellos_rejected},
          {"hellos_wrong_rate", hellos_wrong_rate},
          {"hellos_busy", hellos_busy},
          {"unauthenticated", unauthenticated},
          {"bad_sensor_episodes", bad_sensor_episodes},
          {"planner_failure_episodes", planner_failure_episodes},
          {"faults",
           {{"sent", {{"1", faults_sent_by_code[1]}, {"2", faults_sent_by_code[2]}, {"4", faults_sent_by_code[4]},
                      {"5", faults_sent_by_code[5]}, {"6", faults_sent_by_code[6]}}},
            {"suppressed", faults_suppressed},
            {"received",
             {{"1", faults_received_by_code[1]}, {"2", faults_received_by_code[2]},
              {"3", faults_received_by_code[3]}, {"4", faults_received_by_code[4]},
              {"5", faults_received_by_code[5]}, {"6", faults_received_by_code[6]},
              {"other", faults_received_by_code[0]}}}}}};
  if (reference_enabled)
    j["reference"] = {{"accepted", references_accepted},   {"refused", references_refused},
                      {"busy", references_busy},           {"repeated", references_repeated},
                      {"dropped", references_dropped},     {"unauthenticated", references_unauthenticated},
                      {"commanders", commanders},          {"prefix_cuts", reference_prefix_cuts}};
  if (reference_enabled) {
    j["reference"].update(stream.ToJson());
    j["reference"]["target_change_plans"] = target_change_plans;
  }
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
  UdpControllerLoop loop(c, o);
  return loop.Run();
}

}  // namespace pneuma
