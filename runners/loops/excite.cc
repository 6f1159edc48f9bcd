#include "pneuma/runners/loops/excite.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>

#include "pneuma/common/output_file.h"
#include "pneuma/common/status_line.h"
#include "pneuma/common/clock.h"
#include "pneuma/hardware/protocol/protocol_session.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/hardware/protocol/wire_protocol.h"
#include "pneuma/runners/sysid/log_csv.h"
#include "pneuma/hardware/protocol/key_file.h"

namespace pneuma::sysid {

std::vector<std::string> ExciteOutputPaths(const std::string& out, int n_act) {
  if (n_act <= 1) return {out};
  namespace fs = std::filesystem;
  const fs::path p(out);
  std::vector<std::string> paths;
  for (int i = 0; i < n_act; ++i) {
    fs::path q = p.parent_path() / fmt::format("{}_{:02d}{}", p.stem().string(), i, p.extension().string());
    paths.push_back(q.string());
  }
  return paths;
}

struct ExciteController::Impl {
  explicit Impl(const ExciteOptions& options)
      : o(options),
        key_(options.key_file.empty() ? AuthKey{} : LoadKeyFile(options.key_file)),
        socket(options.listen),
        status(!options.quiet) {}
  const AuthKey* key() const { return o.key_file.empty() ? nullptr : &key_; }

  ExciteSummary Run();

  // Named steps of Run, one job each.
  void Start();
  bool Receive(UdpRecvResult* rr, std::int64_t* now);  // false: nothing arrived (timeouts checked)
  void Handle(std::size_t size, PeerAddress from, std::int64_t now);
  void BeginRun();
  void AnswerState(const SessionAction& a);
  void LogState(const StateMessage& st, std::uint64_t safe_mask, std::int64_t k, bool in_plan);
  void Send(std::size_t len, PeerAddress to);
  void SendShutdown();
  void WriteLogs();
  void PrintStatus(std::int64_t now);
  [[noreturn]] void Fail(const std::string& why);
  void Finish();

  ExciteOptions o;
  AuthKey key_;
  UdpSocket socket;
  StatusLine status;
  std::unique_ptr<ProtocolSession> session;
  ExciteSummary sum;
  int n = 0;
  std::vector<std::vector<double>> plans;  // per actuator, at the driver's rate
  std::vector<SysidLog> logs;
  std::vector<std::uint32_t> last_row_seq;
  std::vector<bool> has_last_row;
  double rate = 0, t_first = 0;
  bool have_first = false;
  std::uint32_t last_seq = 0;
  int vented = 0;
  bool done = false;
  CommandMessage cmd;
  std::uint8_t rx[kMaxWireDatagramSize + 16], tx[kMaxWireDatagramSize];
  std::int64_t start_ns = 0, last_rx_ns = 0;
};

ExciteController::ExciteController(const ExciteOptions& options) : impl_(nullptr) {
  if (options.n_act < 1 || options.n_act > kMaxActuators)
    throw std::invalid_argument(fmt::format("excite: --n-act must be in 1..{}, got {}", kMaxActuators, options.n_act));
  if (options.out.empty()) throw std::invalid_argument("excite: --out is required");
  if (auto why = options.plan.Explain(); !why.empty()) throw std::invalid_argument("excite: " + why);
  if (!(options.rate_hz > 0) || !(options.hello_timeout_s > 0) || !(options.idle_timeout_s > 0) ||
      options.vent_ticks < 0 || !std::isfinite(options.u_safe))
    throw std::invalid_argument("excite: rate, timeouts must be > 0, vent ticks >= 0, u_safe finite");
  impl_ = new Impl(options);
}

ExciteController::~ExciteController() { delete impl_; }

PeerAddress ExciteController::local_address() const { return impl_->socket.local_address(); }

ExciteSummary ExciteController::Run() { return impl_->Run(); }

ExciteSummary ExciteController::Impl::Run() {
  Start();
  while (!done) {
    if (o.stop && o.stop->load()) Fail("stopped before the plan ended");
    std::int64_t now = 0;
    UdpRecvResult rr;
    if (Receive(&rr, &now)) Handle(rr.size, rr.from, now);
    PrintStatus(now);
  }
  SendShutdown();
  Finish();
  return sum;
}

void ExciteController::Impl::Start() {
  n = o.n_act;
  SessionSettings ss;
  ss.n_act = n;
  ss.rate_hz = o.rate_hz;
  ss.key = key();
  session = std::make_unique<ProtocolSession>(ss);
  sum = ExciteSummary{};
  sum.listen = FormatUdpUrl(socket.local_address());
  sum.files = ExciteOutputPaths(o.out, n);
  logs.assign(static_cast<std::size_t>(n), SysidLog{});
  last_row_seq.assign(static_cast<std::size_t>(n), 0);
  has_last_row.assign(static_cast<std::size_t>(n), false);
  for (int i = 0; i < n; ++i) cmd.u[static_cast<std::size_t>(i)] = o.u_safe;
  start_ns = last_rx_ns = MonoNs();
  if (!o.quiet) std::fprintf(stderr, "excite: listening on %s (plan %s, %d actuator(s))\n", sum.listen.c_str(),
                             ExcitationKindName(o.plan.kind), n);
}

// Waits up to 20 ms for a datagram; enforces the HELLO and idle timeouts.
bool ExciteController::Impl::Receive(UdpRecvResult* out, std::int64_t* now) {
  const UdpRecvResult rr = socket.RecvFrom(rx, sizeof rx, 20000);
  *now = MonoNs();
  *out = rr;
  if (rr.status == UdpStatus::kOk) return true;
  if (!session->in_run() && *now - start_ns > static_cast<std::int64_t>(o.hello_timeout_s * 1e9))
    Fail(fmt::format("no driver said HELLO within {} s on {}", o.hello_timeout_s, sum.listen));
  if (session->in_run() && *now - last_rx_ns > static_cast<std::int64_t>(o.idle_timeout_s * 1e9))
    Fail(fmt::format("the driver fell silent for {} s", o.idle_timeout_s));
  if (rr.status == UdpStatus::kError) Fail(fmt::format("receive failed (errno {})", rr.error));
  return false;
}

void ExciteController::Impl::Handle(std::size_t size, PeerAddress from, std::int64_t now) {
  if (session->in_run() && from == session->peer()) last_rx_ns = now;
  const SessionAction a = session->Handle(rx, size, from, now);
  if (a.new_run) {
    last_rx_ns = now;
    BeginRun();
  }
  if (a.reply == SessionReply::kHello) Send(EncodeHello(a.hello, tx, sizeof tx, key()), a.to);
  if (a.reply == SessionReply::kCommand) AnswerState(a);
  if (a.send_fault) Send(EncodeFault(a.fault, tx, sizeof tx, key()), a.to);
  if (a.fault_received) {
    ++sum.faults_received;
    const FaultMessage& f = session->last_fault_received();
    if (!o.quiet)
      std::fprintf(stderr, "excite: driver FAULT %u: %.*s\n", f.code, static_cast<int>(f.Reason().size()),
                   f.Reason().data());
  }
}

// On a terminal, every few seconds: how far the plan is, rows logged, ticks missed.
void ExciteController::Impl::PrintStatus(std::int64_t now) {
  if (!status.Due(now)) return;
  if (!session->in_run()) {
    std::fprintf(stderr, "excite: waiting for the driver's HELLO on %s\n", sum.listen.c_str());
    return;
  }
  const double total = rate > 0 ? static_cast<double>(sum.plan_ticks) / rate : 0;
  const std::size_t rows = logs.empty() ? 0 : logs.front().size();
  std::fprintf(stderr, "excite: t %.1f of %.1f s (plan), %zu rows, %llu missed ticks\n", session->plant_time() - t_first,
               total, rows, static_cast<unsigned long long>(sum.missed_ticks));
}

// A HELLO accepted: the plan is made at the driver's rate, the logs restart.
void ExciteController::Impl::BeginRun() {
  if (sum.runs > 0 && !o.quiet) std::fprintf(stderr, "excite: a new HELLO restarts the experiment\n");
  ++sum.runs;
  rate = session->peer_rate_hz();
  sum.driver_rate_hz = rate;
  plans.clear();
  for (int i = 0; i < n; ++i) {
    ExcitationSettings s = o.plan;
    s.seed = o.plan.seed + static_cast<std::uint64_t>(i);
    plans.push_back(MakeExcitation(s, rate));
  }
  sum.plan_ticks = plans.front().size();
  for (auto& L : logs) {
    L = SysidLog{};
    L.Reserve(sum.plan_ticks);  // no reallocation on the reply path
  }
  std::fill(has_last_row.begin(), has_last_row.end(), false);
  have_first = false;
  vented = 0;
  sum.states = sum.skipped_bad = sum.skipped_stale = sum.removed_safe_mode = sum.missed_ticks = 0;
  for (int i = 0; i < n; ++i) cmd.u[static_cast<std::size_t>(i)] = o.u_safe;
  if (!o.quiet)
    std::fprintf(stderr, "excite: run from %s at %.6g Hz: %zu ticks (%.1f s), then %d vent ticks\n",
                 FormatUdpUrl(session->peer()).c_str(), rate, sum.plan_ticks,
                 static_cast<double>(sum.plan_ticks) / rate, o.vent_ticks);
}

// Answers a STATE with the plan's command for its tick (a newer one is
// logged first); duplicates get the command for the newest state again.
void ExciteController::Impl::AnswerState(const SessionAction& a) {
  const StateMessage& st = session->latest_state();
  if (a.state_advanced) {
    ++sum.states;
    const double t = session->plant_time();
    if (!have_first) {
      t_first = t;
      have_first = true;
      last_seq = st.header.seq - 1;
    }
    sum.missed_ticks += static_cast<std::uint64_t>(st.header.seq - last_seq - 1);
    last_seq = st.header.seq;
    const std::int64_t k = std::llround((t - t_first) * rate);
    const bool in_plan = k >= 0 && static_cast<std::size_t>(k) < sum.plan_ticks;
    LogState(st, a.safe_mask, k, in_plan);
    if (!in_plan && k >= 0) done = ++vented >= std::max(1, o.vent_ticks);
  } else {
    ++sum.duplicates;
  }
  cmd.header = a.command_header;
  cmd.policy_age_ns = 0;
  Send(EncodeCommand(cmd, tx, sizeof tx, key()), a.to);
}

// Sets each actuator's command for plan tick k and logs the samples that
// are usable (see excite.h: bad, stale and driver-safe-mode rows are left out).
void ExciteController::Impl::LogState(const StateMessage& st, std::uint64_t safe_mask, std::int64_t k, bool in_plan) {
  const double t = session->plant_time();
  const bool stale = (st.header.flags & kStateFlagStale) != 0;
  const bool driver_safe = (st.header.flags & kStateFlagSafeMode) != 0;
  if (stale) ++sum.skipped_stale;
  for (int i = 0; i < n; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    SysidLog& L = logs[ii];
    // The previous interval ran on the driver's safe value, not the logged command.
    if (driver_safe && has_last_row[ii] && last_row_seq[ii] + 1 == st.header.seq) {
      for (auto* c : {&L.t, &L.u, &L.p, &L.v, &L.v_dot, &L.p_c, &L.p_r}) c->pop_back();
      ++sum.removed_safe_mode;
    }
    has_last_row[ii] = false;
    const bool bad = ((safe_mask >> i) & 1u) != 0;
    const double u = (!in_plan || bad) ? o.u_safe : plans[ii][static_cast<std::size_t>(k)];
    cmd.u[ii] = u;
    if (bad) ++sum.skipped_bad;
    if (in_plan && !bad && !stale) {
      L.Append(t, u, st.p[ii], st.v[ii], st.v_dot[ii], st.p_c, st.p_r);
      has_last_row[ii] = true;
      last_row_seq[ii] = st.header.seq;
    }
  }
}

void ExciteController::Impl::Send(std::size_t len, PeerAddress to) {
  if (len) socket.SendTo(tx, len, to);
}

// Spec "shutdown": the last all-safe COMMAND, then FAULT 6, so a lockstep
// rig ends its run instead of waiting for the next COMMAND.
void ExciteController::Impl::SendShutdown() {
  if (!session || !session->in_run()) return;
  CommandMessage safe;
  safe.header = session->ShutdownCommandHeader();
  for (int i = 0; i < n; ++i) safe.u[static_cast<std::size_t>(i)] = o.u_safe;
  Send(EncodeCommand(safe, tx, sizeof tx, key()), session->peer());
  const FaultMessage f = session->ShutdownFault("shutdown: the excitation plan ended");
  Send(EncodeFault(f, tx, sizeof tx, key()), session->peer());
}

// Every actuator's log appears, or none (CommitTogether).
void ExciteController::Impl::WriteLogs() {
  std::uint64_t rows = 0;
  std::vector<std::unique_ptr<OutputFile>> files;
  std::vector<OutputFile*> all;
  for (int i = 0; i < n; ++i) {
    auto& L = logs[static_cast<std::size_t>(i)];
    L.source = sum.files[static_cast<std::size_t>(i)];
    files.push_back(std::make_unique<OutputFile>(L.source, o.force));
    files.back()->Write(LogCsvText(L));
    all.push_back(files.back().get());
    rows = std::max<std::uint64_t>(rows, L.size());
  }
  CommitTogether(all);
  sum.rows = rows;
}

void ExciteController::Impl::Fail(const std::string& why) {
  SendShutdown();
  std::string msg = "excite: " + why;
  if (sum.states > 0) {
    WriteLogs();
    msg += fmt::format("; the {} row(s) recorded so far are in {}", sum.rows, sum.files.front());
    if (n > 1) msg += " ...";
  }
  throw std::runtime_error(msg);
}

void ExciteController::Impl::Finish() {
  sum.dropped = session->counters().Dropped();
  sum.unauthenticated = session->counters().unauthenticated;
  sum.hellos_busy = session->counters().hellos_busy;
  WriteLogs();
  if (sum.rows < kMinLogRows)
    throw std::runtime_error(fmt::format("excite: only {} row(s) recorded in {} (a fit needs {})", sum.rows,
                                         sum.files.front(), kMinLogRows));
  if (!o.quiet)
    std::fprintf(stderr,
                 "excite: %llu rows per actuator in %s%s; %llu missed ticks, %llu stale, %llu bad samples, %llu rows "
                 "removed after driver safe mode, %llu duplicate STATEs, %llu driver FAULTs\n",
                 static_cast<unsigned long long>(sum.rows), sum.files.front().c_str(), n > 1 ? " ..." : "",
                 static_cast<unsigned long long>(sum.missed_ticks), static_cast<unsigned long long>(sum.skipped_stale),
                 static_cast<unsigned long long>(sum.skipped_bad),
                 static_cast<unsigned long long>(sum.removed_safe_mode),
                 static_cast<unsigned long long>(sum.duplicates), static_cast<unsigned long long>(sum.faults_received));
}

}  // namespace pneuma::sysid
