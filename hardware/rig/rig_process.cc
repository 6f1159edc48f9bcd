#include "pneuma/hardware/rig/rig_process.h"

#include <fmt/format.h>
#include <signal.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <vector>

#include "pneuma/common/signals.h"
#include "pneuma/common/status_line.h"
#include "pneuma/common/latency_stats.h"
#include "pneuma/hardware/sim/in_process_driver.h"
#include "pneuma/hardware/protocol/rate_limiter.h"
#include "pneuma/common/output_file.h"
#include "pneuma/hardware/sim/rig_log.h"
#include "pneuma/hardware/sim/sim_rig.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/hardware/protocol/wire_protocol.h"
#include "pneuma/hardware/protocol/protocol_session.h"
#include "pneuma/hardware/protocol/key_file.h"

namespace pneuma {
namespace {

constexpr std::int64_t kWaitSliceUs = 20000;       // receive waits are cut in slices to notice a stop request
constexpr std::int64_t kDeadlineMarginNs = 200000; // stop polling this long before a deadline; sleep the rest
constexpr int kMaxFaultLines = 10;                 // controller FAULTs printed per code before going quiet

struct Outcome {
  int code;
  std::string message;
};

class RigRun {
 public:
  RigRun(const RigOptions& o, RigSummary& s) : o_(o), s_(s), status_(!o.quiet) {}

  int Run();

 private:
  bool StopRequested() const {
    if (StopSignals::received() != 0) return true;
    return o_.stop != nullptr && o_.stop->load();
  }
  const AuthKey* key() const { return has_key_ ? &key_ : nullptr; }
  void DecodeError(DecodeResult r) {
    if (r == DecodeResult::kUnauthenticated) ++s_.unauthenticated;
    ++s_.decode_errors;
    ++s_.decode_errors_by_reason[static_cast<std::size_t>(r)];
  }
  // True for a datagram to handle; counts one too large to be the protocol's.
  bool Received(const UdpRecvResult& r) {
    if (r.status == UdpStatus::kTruncated) {
      ++s_.decode_errors;
      ++s_.oversized;
    }
    return r.status == UdpStatus::kOk;
  }
  void Send(const std::uint8_t* data, std::size_t size) {
    if (size == 0 || socket_->SendTo(data, size, controller_) != UdpStatus::kOk) ++s_.send_errors;
  }
  int Hello();
  void SendHello();
  void MaybeReconnect();
  static int FaultSlot(std::uint32_t code) { return code >= 1 && code <= 6 ? static_cast<int>(code) : 0; }
  void SendState(std::uint32_t seq, std::uint64_t t_ns);
  // Handles one datagram received during the run; true when it is the valid
  // COMMAND of the current tick (now in held_).
  bool Handle(std::size_t size, PeerAddress from, std::uint32_t seq, bool served);
  void HandleFault(std::size_t size);
  void CloseTick(bool served, double command_offset_s);
  void PrintStatus(std::int64_t max_ticks);
  void ApplyAndAdvance(const double* u, double command_offset_s);
  void Finish();

  const RigOptions& o_;
  RigSummary& s_;
  StatusLine status_;
  std::unique_ptr<SimRig> rig_;
  std::unique_ptr<UdpSocket> socket_;
  std::unique_ptr<RigLog> log_;
  std::unique_ptr<DriverWatchdog> watchdog_;
  std::unique_ptr<DriverLink> link_;
  AuthKey key_;
  bool has_key_ = false;
  std::uint32_t hello_seq_ = 0;
  bool reopened_ = false;  // a reconnect HELLO was answered since the flag was cleared
  bool end_run_ = false;   // lockstep: FAULT 6 ends the run
  bool reconnect_told_ = false;
  bool heard_command_ = false;  // a valid COMMAND (in time or late) arrived in this tick
  RateLimiter watchdog_faults_;
  PeerAddress controller_{};
  int n_ = 0;

  std::uint8_t rx_[kMaxWireDatagramSize + 64];
  std::uint8_t tx_[kMaxWireDatagramSize];
  StateMessage state_;
  CommandMessage command_;
  FaultMessage fault_;
  HelloMessage hello_;
  double held_[kMaxActuators];
  double applied_[kMaxActuators];
  int fault_lines_[7] = {0, 0, 0, 0, 0, 0, 0};
  LatencyHistogram jitter_;
  LatencyHistogram plant_;
};

void RigRun::SendHello() {
  const std::int64_t now = MonoNs();
  hello_.header.seq = hello_seq_;
  hello_.header.n_act = static_cast<std::uint16_t>(n_);
  hello_.header.flags = 0;
  // The driver's clock: plant time in lockstep, so a reconnect's HELLO is
  // stamped after the first one (the replayed-HELLO rule).
  hello_.header.t_ns = o_.lockstep ? static_cast<std::uint64_t>(rig_->now_ns()) : static_cast<std::uint64_t>(now);
  hello_.rate_hz = o_.config.rate_hz;
  Send(tx_, EncodeHello(hello_, tx_, sizeof tx_, key()));
  link_->HelloSent(hello_seq_++, now);
  ++s_.hellos_sent;
}

void RigRun::MaybeReconnect() {
  if (!link_->HelloDue(MonoNs())) return;
  if (link_->reconnecting() && !reconnect_told_) {
    reconnect_told_ = true;  // once per reconnect episode
    if (!o_.quiet)
      std::fprintf(stderr, "pneuma rig: no run at the controller (restarted?); re-sending HELLO every %.3g s\n",
                   o_.hello_interval_s);
  }
  SendHello();
}

int RigRun::Hello() {
  const std::int64_t start = MonoNs();
  const std::int64_t give_up = start + static_cast<std::int64_t>(o_.hello_timeout_s * 1e9);
  bool told_busy = false;
  for (;;) {
    if (StopRequested()) {
      std::fprintf(stderr, "pneuma rig: interrupted while waiting for the controller's HELLO reply\n");
      s_.stopped_by_signal = true;
      return kRigExitOk;
    }
    std::int64_t now = MonoNs();
    if (link_->HelloDue(now)) SendHello();
    if (now >= give_up) {
      std::fprintf(stderr,
                   "pneuma rig: error: no HELLO reply from the controller at %s within %.3g s (%llu HELLOs sent%s); "
                   "is the controller running and listening there?\n",
                   FormatUdpUrl(controller_).c_str(), o_.hello_timeout_s,
                   static_cast<unsigned long long>(s_.hellos_sent),
                   told_busy ? "; it answered FAULT 5: busy with another driver's run" : "");
      return kRigExitNoController;
    }
    const UdpRecvResult r =
        socket_->RecvFrom(rx_, sizeof rx_, std::clamp<std::int64_t>((give_up - now) / 1000, 1, kWaitSliceUs));
    if (!Received(r)) continue;
    if (r.from != controller_) {
      ++s_.other_peer;
      continue;
    }
    Header h;
    if (const DecodeResult dr = DecodeHeader(rx_, r.size, &h, key()); dr != DecodeResult::kOk) {
      DecodeError(dr);
      continue;
    }
    if (h.type == MessageType::kFault) {
      if (const DecodeResult dr = DecodeFault(rx_, r.size, &fault_, key()); dr != DecodeResult::kOk) {
        DecodeError(dr);
        continue;
      }
      ++s_.controller_faults;
      ++s_.controller_faults_by_code[FaultSlot(fault_.code)];
      link_->OnFault(fault_, MonoNs());
      if (fault_.code == kFaultProtocolError) {
        std::fprintf(stderr,
                     "pneuma rig: error: the controller rejected HELLO (n_act %d, rate %g Hz) with FAULT 4: %.*s\n",
                     n_, o_.config.rate_hz, static_cast<int>(fault_.reason_len), fault_.reason.data());
        return kRigExitBadInput;
      }
      if (fault_.code == kFaultBusy) {
        if (!told_busy && !o_.quiet)
          std::fprintf(stderr, "pneuma rig: controller busy (FAULT 5: %.*s); retrying HELLO every 0.25 s\n",
                       static_cast<int>(fault_.reason_len), fault_.reason.data());
        told_busy = true;
        continue;
      }
      std::fprintf(stderr, "pneuma rig: controller FAULT code %u before the run: %.*s\n", fault_.code,
                   static_cast<int>(fault_.reason_len), fault_.reason.data());
      continue;
    }
    if (h.type != MessageType::kHello) {
      ++s_.wrong_type;  // a COMMAND before the run: nothing to answer
      continue;
    }
    HelloMessage reply;
    if (const DecodeResult dr = DecodeHello(rx_, r.size, &reply, key()); dr != DecodeResult::kOk) {
      DecodeError(dr);
      continue;
    }
    if (reply.header.n_act != n_) {
      std::fprintf(stderr, "pneuma rig: error: the controller runs %u actuators, the rig %d\n", reply.header.n_act, n_);
      return kRigExitBadInput;
    }
    if (!link_->OnHelloReply(reply.header.seq)) {  // not one of ours
      ++s_.wrong_type;
      continue;
    }
    if (!o_.quiet && std::isfinite(reply.rate_hz) && std::fabs(reply.rate_hz - o_.config.rate_hz) > 1e-9)
      std::fprintf(stderr, "pneuma rig: note: controller rate %g Hz, rig rate %g Hz\n", reply.rate_hz,
                   o_.config.rate_hz);
    return -1;  // connected
  }
}

void RigRun::SendState(std::uint32_t seq, std::uint64_t t_ns) {
  const RigSensors& sensors = rig_->sensors();
  FillStateMessage(sensors, state_);
  state_.header.seq = seq;
  state_.header.t_ns = t_ns;
  state_.header.flags = static_cast<std::uint16_t>((watchdog_->safe_mode() ? kStateFlagSafeMode : 0) |
                                                   (sensors.stale ? kStateFlagStale : 0));
  Send(tx_, EncodeState(state_, tx_, sizeof tx_, key()));
  ++s_.states_sent;
}

void RigRun::HandleFault(std::size_t size) {
  if (const DecodeResult dr = DecodeFault(rx_, size, &fault_, key()); dr != DecodeResult::kOk) {
    DecodeError(dr);
    return;
  }
  if (fault_.header.n_act != n_) {
    ++s_.wrong_n_act;
    return;
  }
  const int slot = FaultSlot(fault_.code);
  ++s_.controller_faults;
  ++s_.controller_faults_by_code[slot];
  if (link_->OnFault(fault_, MonoNs())) {
    s_.shutdown_received = true;
    end_run_ = o_.lockstep;  // a lockstep rig would wait for the next COMMAND forever
  }
  MaybeReconnect();  // FAULT 4 "STATE before HELLO": at once
  if (fault_lines_[slot] < kMaxFaultLines) {
    ++fault_lines_[slot];
    std::fprintf(stderr, "pneuma rig: controller FAULT code %u (seq %u): %.*s%s\n", fault_.code, fault_.header.seq,
                 static_cast<int>(fault_.reason_len), fault_.reason.data(),
                 fault_lines_[slot] == kMaxFaultLines ? " (further FAULTs of this code are only counted)" : "");
  }
}

bool RigRun::Handle(std::size_t size, PeerAddress from, std::uint32_t seq, bool served) {
  if (from != controller_) {
    ++s_.other_peer;
    return false;
  }
  Header h;
  if (const DecodeResult dr = DecodeHeader(rx_, size, &h, key()); dr != DecodeResult::kOk) {
    DecodeError(dr);
    return false;
  }
  if (!AcceptedByDriver(h.type)) {
    ++s_.wrong_type;
    return false;
  }
  if (h.type == MessageType::kFault) {
    HandleFault(size);
    return false;
  }
  if (h.type == MessageType::kHello) {
    HelloMessage reply;
    if (const DecodeResult dr = DecodeHello(rx_, size, &reply, key()); dr != DecodeResult::kOk) {
      DecodeError(dr);
    } else if (reply.header.n_act == n_ && link_->OnHelloReply(reply.header.seq)) {
      reopened_ = true;  // the controller (restarted?) took the run up again
      reconnect_told_ = false;
      s_.reconnects = link_->reconnects();
      if (!o_.quiet) std::fprintf(stderr, "pneuma rig: reconnected: the controller answered HELLO\n");
    } else {
      ++s_.wrong_type;  // a late reply to a retried HELLO
    }
    return false;
  }
  if (const DecodeResult dr = DecodeCommand(rx_, size, &command_, key()); dr != DecodeResult::kOk) {
    DecodeError(dr);
    return false;
  }
  if (command_.header.n_act != n_) {
    ++s_.wrong_n_act;
    return false;
  }
  heard_command_ = true;  // the controller holds the run, even if this one is late
  if (command_.header.seq != seq) {
    ++s_.late_commands;  // answers an older STATE (or is bogus): not in time, not applied
    return false;
  }
  if (served) {
    ++s_.duplicate_commands;
    return false;
  }
  const RigConfig& c = rig_->config();
  for (int i = 0; i < n_; ++i) {
    const double u = command_.u[i];
    if (u < c.u_min || u > c.u_max) ++s_.clamped_commands;
    held_[i] = std::clamp(u, c.u_min, c.u_max);
  }
  watchdog_->OnValidCommand();
  ++s_.commands_in_time;
  return true;
}

void RigRun::ApplyAndAdvance(const double* u, double command_offset_s) {
  // The row pairs the readings sent in this tick's STATE with the command
  // applied after them.
  const RigSensors& sensors = rig_->sensors();
  if (log_) log_->Append(static_cast<double>(sensors.t_ns) / 1e9, u, sensors);
  const std::int64_t t0 = MonoNs();
  rig_->Advance(u, command_offset_s);
  plant_.Add(static_cast<double>(MonoNs() - t0) * 1e-3);
  ++s_.ticks;
}

// Closes the tick: the watchdog decides; an unserved tick advances the
// plant now with the held command, or the safe value once tripped.
void RigRun::CloseTick(bool served, double command_offset_s) {
  if (!served) ++s_.missed_ticks;
  link_->OnTick(served || heard_command_);
  heard_command_ = false;
  if (served) reconnect_told_ = false;
  MaybeReconnect();
  const WatchdogTick tick = watchdog_->OnTick();
  // FAULT 3 once per trip, and at most one per watchdog_fault_interval_s: a
  // link that flaps trips often, and STATE flag bit 0 carries safe mode
  // every tick anyway.
  if (tick.send_fault && watchdog_faults_.Allow(MonoNs())) {
    fault_ = MakeFault(kFaultWatchdog, state_.header.seq, static_cast<std::uint16_t>(n_), state_.header.t_ns,
                       "driver watchdog: 3 ticks without a valid COMMAND; every valve at its safe value");
    Send(tx_, EncodeFault(fault_, tx_, sizeof tx_, key()));
    ++s_.watchdog_faults_sent;
  } else if (tick.send_fault) {
    ++s_.watchdog_faults_suppressed;
  }
  if (served) return;  // already advanced at the command's arrival
  if (tick.safe_mode) ++s_.vented_ticks;
  for (int i = 0; i < n_; ++i) applied_[i] = tick.safe_mode ? watchdog_->safe_value() : held_[i];
  ApplyAndAdvance(applied_, command_offset_s);
}

// On a terminal, every few seconds: plant time, ticks, and what went wrong so far.
void RigRun::PrintStatus(std::int64_t max_ticks) {
  if (!status_.enabled() || !status_.Due(MonoNs())) return;  // no clock read per tick when off
  const double t = static_cast<double>(rig_->now_ns()) * 1e-9;
  if (max_ticks > 0)
    fmt::print(stderr, "pneuma rig: t {:.1f} of {:.1f} s, ", t, static_cast<double>(max_ticks) / o_.config.rate_hz);
  else
    fmt::print(stderr, "pneuma rig: t {:.1f} s, ", t);
  fmt::print(stderr, "{} ticks, {} missed, {} late, {} vented, reconnects {}\n", s_.ticks, s_.missed_ticks,
             s_.late_commands, s_.vented_ticks, s_.reconnects);
}

void RigRun::Finish() {
  // Vent every valve; the final row records it at the end time.
  for (int i = 0; i < n_; ++i) applied_[i] = watchdog_->safe_value();
  if (log_) {
    const RigSensors& sensors = rig_->sensors();
    log_->Append(static_cast<double>(sensors.t_ns) / 1e9, applied_, sensors);
    s_.log_rows = log_->rows();
    log_->Commit();  // a failed write ends the run with an error naming the file
  }
  s_.watchdog_trips = watchdog_->trips();
  s_.integration_failures = rig_->integration_failures();
  s_.plant_p50_us = plant_.Quantile(0.5);
  s_.plant_p99_us = plant_.Quantile(0.99);
  s_.plant_max_us = plant_.max();
  if (s_.jitter_measured) {
    s_.jitter_p50_us = jitter_.Quantile(0.5);
    s_.jitter_p99_us = jitter_.Quantile(0.99);
    s_.jitter_max_us = jitter_.max();
  }
}

int RigRun::Run() {
  // ---- cold path: validate, build, bind ----
  if (auto why = o_.config.Explain(); !why.empty()) {
    std::fprintf(stderr, "pneuma rig: error: %s\n", why.c_str());
    return kRigExitBadInput;
  }
  if (o_.controller.empty()) {
    std::fprintf(stderr, "pneuma rig: error: no controller address (udp://HOST:PORT)\n");
    return kRigExitBadInput;
  }
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!(std::isfinite(o_.duration_s) && o_.duration_s >= 0) || o_.ticks < 0 || !positive(o_.hello_interval_s) ||
      !positive(o_.hello_timeout_s) || !positive(o_.tick_timeout_s) ||
      !(std::isfinite(o_.watchdog_fault_interval_s) && o_.watchdog_fault_interval_s >= 0)) {
    std::fprintf(stderr,
                 "pneuma rig: error: duration, ticks and the FAULT 3 interval must be >= 0, hello interval / timeout "
                 "and tick timeout > 0\n");
    return kRigExitBadInput;
  }
  try {
    controller_ = ParseUdpUrl(o_.controller);
    if (controller_.port == 0) throw std::invalid_argument("the controller address needs a port other than 0");
    ParseUdpUrl(o_.bind);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pneuma rig: error: %s\n", e.what());
    return kRigExitBadInput;
  }
  try {
    if (!o_.key_file.empty()) {
      key_ = LoadKeyFile(o_.key_file);
      has_key_ = true;
    }
    rig_ = std::make_unique<SimRig>(o_.config);
    watchdog_ = std::make_unique<DriverWatchdog>(o_.watchdog);
    DriverLinkSettings ls;
    ls.hello_interval_ns = std::max<std::int64_t>(1000000, static_cast<std::int64_t>(o_.hello_interval_s * 1e9));
    link_ = std::make_unique<DriverLink>(ls);
    watchdog_faults_ = RateLimiter(static_cast<std::int64_t>(o_.watchdog_fault_interval_s * 1e9));
    socket_ = std::make_unique<UdpSocket>(o_.bind);
    if (!o_.log_dir.empty()) log_ = std::make_unique<RigLog>(o_.log_dir, o_.config.n_act, o_.force);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "pneuma rig: error: %s\n", e.what());
    return kRigExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pneuma rig: error: %s\n", e.what());
    return kRigExitRuntimeError;
  }
  n_ = rig_->n_act();
  s_.lockstep = o_.lockstep;
  s_.n_act = n_;
  s_.rate_hz = o_.config.rate_hz;
  s_.bound = FormatUdpUrl(socket_->local_address());
  std::fill(held_, held_ + kMaxActuators, watchdog_->safe_value());
  std::fill(applied_, applied_ + kMaxActuators, watchdog_->safe_value());
  if (!o_.quiet)
    std::fprintf(stderr, "pneuma rig: %s -> controller %s, %d actuators (%s), %g Hz, %s, seed %llu\n",
                 s_.bound.c_str(), FormatUdpUrl(controller_).c_str(), n_, RigModeName(rig_->mode()),
                 o_.config.rate_hz, o_.lockstep ? "lockstep" : "real time",
                 static_cast<unsigned long long>(o_.config.seed));

  const int hello = Hello();
  if (hello >= 0) return hello;

  // ---- the tick loop: no allocation from here on ----
  std::int64_t max_ticks = o_.ticks > 0 ? o_.ticks : -1;
  if (o_.duration_s > 0) {
    const std::int64_t by_duration =
        std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(o_.duration_s * o_.config.rate_hz - 1e-9)));
    max_ticks = max_ticks < 0 ? by_duration : std::min(max_ticks, by_duration);
  }
  const std::int64_t period = rig_->tick_ns();
  const std::int64_t tick_timeout = static_cast<std::int64_t>(o_.tick_timeout_s * 1e9);
  s_.jitter_measured = !o_.lockstep;
  const std::int64_t wall0 = MonoNs();
  const std::int64_t t0 = wall0 + period;  // real time: first deadline one tick ahead
  for (std::int64_t k = 0; max_ticks < 0 || k < max_ticks; ++k) {
    if (StopRequested()) break;
    const auto seq = static_cast<std::uint32_t>(k);
    bool served = false;
    bool interrupted = false;
    if (o_.lockstep) {
      SendState(seq, static_cast<std::uint64_t>(rig_->now_ns()));
      std::int64_t give_up = MonoNs() + tick_timeout;
      while (!served) {
        const std::int64_t left = give_up - MonoNs();
        if (left <= 0) break;
        if (StopRequested()) {
          interrupted = true;
          break;
        }
        const UdpRecvResult r =
            socket_->RecvFrom(rx_, sizeof rx_, std::clamp<std::int64_t>(left / 1000, 1, kWaitSliceUs));
        if (Received(r) && Handle(r.size, r.from, seq, false)) {
          served = true;
          ApplyAndAdvance(held_, 0.0);
        }
        if (end_run_) break;
        if (reopened_) {  // the new run has not seen this tick's STATE: send it again
          reopened_ = false;
          SendState(seq, static_cast<std::uint64_t>(rig_->now_ns()));
          give_up = MonoNs() + tick_timeout;
        }
      }
      if (interrupted || (end_run_ && !served)) break;
      CloseTick(served, 0.0);
      PrintStatus(max_ticks);
      if (end_run_) break;
      continue;
    }
    // Real time: absolute deadlines.
    const std::int64_t deadline = t0 + k * period;
    const std::int64_t next = deadline + period;
    timespec ts{static_cast<time_t>(deadline / 1000000000), static_cast<long>(deadline % 1000000000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && !StopRequested()) {
    }
    if (StopRequested()) break;
    const std::int64_t sent_at = MonoNs();
    jitter_.Add(static_cast<double>(sent_at - deadline) * 1e-3);
    SendState(seq, static_cast<std::uint64_t>(sent_at));
    for (;;) {
      const std::int64_t left = next - kDeadlineMarginNs - MonoNs();
      if (left <= 0 || StopRequested()) break;
      const UdpRecvResult r =
          socket_->RecvFrom(rx_, sizeof rx_, std::clamp<std::int64_t>(left / 1000, 1, kWaitSliceUs));
      if (Received(r) && Handle(r.size, r.from, seq, served)) {
        served = true;
        ApplyAndAdvance(held_, static_cast<double>(MonoNs() - deadline) * 1e-9);
      }
    }
    ts = timespec{static_cast<time_t>(next / 1000000000), static_cast<long>(next % 1000000000)};
    while (!StopRequested() && clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    // Whatever arrived before the deadline is in time.
    for (;;) {
      const UdpRecvResult r = socket_->RecvFrom(rx_, sizeof rx_, 0);
      if (r.status == UdpStatus::kTimeout || r.status == UdpStatus::kError) break;
      if (Received(r) && Handle(r.size, r.from, seq, served)) {
        served = true;
        ApplyAndAdvance(held_, static_cast<double>(MonoNs() - deadline) * 1e-9);
      }
    }
    CloseTick(served, 0.0);
    PrintStatus(max_ticks);
  }
  s_.wall_s = static_cast<double>(MonoNs() - wall0) * 1e-9;
  s_.ticks_per_s = s_.wall_s > 0 ? static_cast<double>(s_.ticks) / s_.wall_s : 0.0;
  s_.stopped_by_signal = StopRequested();
  Finish();
  return kRigExitOk;
}

void PrintSummary(const RigSummary& s) {
  std::string jitter = s.jitter_measured
                           ? fmt::format("{:.0f}/{:.0f}/{:.0f} us", s.jitter_p50_us, s.jitter_p99_us, s.jitter_max_us)
                           : std::string("n/a (lockstep)");
  fmt::print(stderr,
             "pneuma rig: {} ticks in {:.3f} s ({:.0f} ticks/s, {}){}\n"
             "  commands in time {}, missed ticks {}, late {}, duplicate {}, clamped values {}\n"
             "  watchdog trips {} (FAULT 3 sent {}, rate-limited {}), vented ticks {}, controller faults {} "
             "(code 1: {}, 2: {}, 3: {}, 4: {}, 5: {}, 6: {}, other: {}), reconnects {}{}\n"
             "  dropped: malformed {} (unauthenticated {}), wrong type {}, wrong n_act {}, other peer {}; send errors {}\n"
             "  jitter p50/p99/max {}; plant step p50/p99/max {:.0f}/{:.0f}/{:.0f} us; log rows {}\n",
             s.ticks, s.wall_s, s.ticks_per_s, s.lockstep ? "lockstep" : "real time",
             s.stopped_by_signal ? ", stopped by signal" : "", s.commands_in_time, s.missed_ticks, s.late_commands,
             s.duplicate_commands, s.clamped_commands, s.watchdog_trips, s.watchdog_faults_sent,
             s.watchdog_faults_suppressed, s.vented_ticks, s.controller_faults,
             s.controller_faults_by_code[1], s.controller_faults_by_code[2], s.controller_faults_by_code[3],
             s.controller_faults_by_code[4], s.controller_faults_by_code[5], s.controller_faults_by_code[6],
             s.controller_faults_by_code[0], s.reconnects,
             !s.shutdown_received ? "" : s.lockstep ? ", ended by the controller's FAULT 6" : ", FAULT 6 received",
             s.decode_errors, s.unauthenticated, s.wrong_type,
             s.wrong_n_act, s.other_peer, s.send_errors, jitter, s.plant_p50_us, s.plant_p99_us, s.plant_max_us,
             s.log_rows);
  if (s.integration_failures > 0)
    fmt::print(stderr, "  WARNING: {} plant integration failures\n", s.integration_failures);
}

}  // namespace

std::string RigSummaryJson(const RigSummary& s) {
  const auto& f = s.controller_faults_by_code;
  std::string by_reason;
  for (std::size_t r = 1; r < kDecodeResultCount; ++r)
    by_reason += fmt::format("{}\"{}\":{}", r > 1 ? "," : "", DecodeResultName(static_cast<DecodeResult>(r)),
                             s.decode_errors_by_reason[r]);
  return fmt::format(
      "{{\"lockstep\":{},\"n_act\":{},\"rate_hz\":{},\"bound\":\"{}\",\"hellos_sent\":{},\"ticks\":{},"
      "\"states_sent\":{},\"commands_in_time\":{},\"missed_ticks\":{},\"late_commands\":{},"
      "\"duplicate_commands\":{},\"clamped_commands\":{},\"watchdog_trips\":{},\"watchdog_faults_sent\":{},"
      "\"watchdog_faults_suppressed\":{},\"vented_ticks\":{},"
      "\"controller_faults\":{},\"controller_faults_by_code\":{{\"1\":{},\"2\":{},\"3\":{},\"4\":{},\"5\":{},\"6\":{},\"other\":{}}},"
      "\"reconnects\":{},\"shutdown_received\":{},\"unauthenticated\":{},"
      "\"decode_errors\":{},\"decode_errors_by_reason\":{{{}}},\"oversized\":{},\"wrong_type\":{},\"wrong_n_act\":{},\"other_peer\":{},\"send_errors\":{},"
      "\"integration_failures\":{},\"log_rows\":{},\"jitter_us\":{},\"plant_us\":{{\"p50\":{},\"p99\":{},"
      "\"max\":{}}},\"wall_s\":{},\"ticks_per_s\":{},\"stopped_by_signal\":{}}}",
      s.lockstep, s.n_act, s.rate_hz, s.bound, s.hellos_sent, s.ticks, s.states_sent, s.commands_in_time,
      s.missed_ticks, s.late_commands, s.duplicate_commands, s.clamped_commands, s.watchdog_trips,
      s.watchdog_faults_sent, s.watchdog_faults_suppressed, s.vented_ticks, s.controller_faults, f[1], f[2], f[3],
      f[4], f[5], f[6], f[0], s.reconnects, s.shutdown_received, s.unauthenticated, s.decode_errors, by_reason, s.oversized, s.wrong_type,
      s.wrong_n_act, s.other_peer, s.send_errors, s.integration_failures, s.log_rows,
      s.jitter_measured ? fmt::format("{{\"p50\":{},\"p99\":{},\"max\":{}}}", s.jitter_p50_us, s.jitter_p99_us,
                                      s.jitter_max_us)
                        : std::string("null"),
      s.plant_p50_us, s.plant_p99_us, s.plant_max_us, s.wall_s, s.ticks_per_s, s.stopped_by_signal);
}

int RunRig(const RigOptions& options, RigSummary* summary) {
  RigSummary local;
  RigSummary& s = summary ? *summary : local;
  s = RigSummary{};
  int code = kRigExitRuntimeError;
  bool ran = false;
  try {
    StopSignals guard(options.install_signal_handlers);
    RigRun run(options, s);
    code = run.Run();
    ran = s.hellos_sent > 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pneuma rig: error: %s\n", e.what());
    return kRigExitRuntimeError;
  }
  if (ran && code == kRigExitOk) {
    if (!options.quiet) PrintSummary(s);
    if (!options.summary_path.empty()) {
      try {
        WriteFileAtomic(options.summary_path, RigSummaryJson(s) + "\n", options.force);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "pneuma rig: error: %s\n", e.what());
        return kRigExitRuntimeError;
      }
    }
  }
  return code;
}

}  // namespace pneuma
