#include "pneuma/hardware/protocol/protocol_session.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "pneuma/hardware/protocol/sensor_validity.h"

namespace pneuma {
namespace {

bool PositiveFinite(double x) { return std::isfinite(x) && x > 0.0; }

int PopCount(std::uint64_t x) {
  int n = 0;
  for (; x != 0; x &= x - 1) ++n;
  return n;
}

// Reason text of a FAULT 1 naming the actuators whose episode it reports,
// after the count of episodes held back since the previous FAULT 1 (first,
// so a long actuator list cannot truncate it away).
// Written into a stack buffer: the reply path does not allocate.
void BadSensorReason(std::uint64_t new_mask, bool supply_bad, std::uint64_t held_back,
                     FaultMessage* fault) {
  char text[kMaxReasonLength + 1];
  int len = std::snprintf(text, sizeof text, "bad sensor data%s; ",
                          supply_bad ? " (p_c or p_r not finite and positive)" : "");
  if (held_back > 0)
    len += std::snprintf(text + len, sizeof text - static_cast<std::size_t>(len),
                         "%llu episode(s) held back by the rate limit since the last FAULT 1; ",
                         static_cast<unsigned long long>(held_back));
  len += std::snprintf(text + len, sizeof text - static_cast<std::size_t>(len), "actuators");
  for (int i = 0; i < kMaxActuators && len < static_cast<int>(kMaxReasonLength); ++i) {
    if ((new_mask >> i) & 1u)
      len += std::snprintf(text + len, sizeof text - static_cast<std::size_t>(len), " %d", i);
  }
  // snprintf reports the untruncated length; SetReason caps it at 200 bytes.
  if (len > static_cast<int>(kMaxReasonLength)) len = static_cast<int>(kMaxReasonLength);
  fault->SetReason(std::string_view(text, static_cast<std::size_t>(len)));
}

}  // namespace

const char* DropReasonName(DropReason reason) {
  switch (reason) {
    case DropReason::kNone: return "none";
    case DropReason::kMalformed: return "malformed";
    case DropReason::kWrongType: return "wrong_type";
    case DropReason::kNoRun: return "no_run";
    case DropReason::kOtherPeer: return "other_peer";
    case DropReason::kWrongNAct: return "wrong_n_act";
    case DropReason::kImplausible: return "implausible";
    case DropReason::kUnauthenticated: return "unauthenticated";
    case DropReason::kReplayedHello: return "replayed_hello";
  }
  return "unknown";
}

std::uint64_t SessionCounters::Dropped() const {
  std::uint64_t n = wrong_type + no_run + other_peer + wrong_n_act + faults_other_peer +
                   implausible_seq + implausible_time + unauthenticated + replayed_hellos;
  for (std::uint64_t m : malformed) n += m;
  return n;
}

ProtocolSession::ProtocolSession(const SessionSettings& settings)
    : settings_(settings),
      drop_faults_(settings.protocol_fault_interval_ns),
      hello_faults_(settings.hello_fault_interval_ns),
      busy_faults_(settings.busy_fault_interval_ns) {
  sensor_faults_.fill(RateLimiter(settings.sensor_fault_interval_ns));
  if (settings.n_act < 1 || settings.n_act > kMaxActuators)
    throw std::invalid_argument("ProtocolSession: n_act must be in 1..64, got " +
                                std::to_string(settings.n_act));
  if (!PositiveFinite(settings.rate_hz))
    throw std::invalid_argument("ProtocolSession: rate_hz must be finite and positive");
  if (settings.protocol_fault_interval_ns < 0 || settings.hello_fault_interval_ns < 0 ||
      settings.sensor_fault_interval_ns < 0 || settings.busy_fault_interval_ns < 0)
    throw std::invalid_argument("ProtocolSession: FAULT rate-limit intervals must be >= 0");
  if (settings.lease_ns <= 0) throw std::invalid_argument("ProtocolSession: the run lease must be > 0");
  if (!(std::isfinite(settings.tick_s) && settings.tick_s >= 0.0))
    throw std::invalid_argument("ProtocolSession: tick_s must be finite and >= 0");
}

SessionAction ProtocolSession::Handle(const std::uint8_t* data, std::size_t size,
                                      PeerAddress from, std::int64_t now_ns) {
  SessionAction action;
  action.to = from;
  // DecodeHeader learns the type; the typed decoder then repeats the framing
  // checks (one more CRC over <= 1648 bytes, about a microsecond) in
  // exchange for decoders that cannot be called on an unchecked header.
  Header header;
  const DecodeResult r = DecodeHeader(data, size, &header, settings_.key);
  if (r == DecodeResult::kUnauthenticated) {
    ++counters_.unauthenticated;
    action.drop = DropReason::kUnauthenticated;
    return action;
  }
  if (r != DecodeResult::kOk) {
    // With a key nothing unauthenticated is answered, not even a FAULT 4.
    Drop(DropReason::kMalformed, r, nullptr, now_ns, &action, settings_.key == nullptr);
    return action;
  }
  switch (header.type) {
    case MessageType::kHello: HandleHello(data, size, from, now_ns, &action); break;
    case MessageType::kState: HandleState(data, size, from, now_ns, &action); break;
    case MessageType::kFault: HandleFault(data, size, from, now_ns, &action); break;
    case MessageType::kCommand:
    case MessageType::kReference:     // DecodeHeader refuses 5 and 6 on this link;
    case MessageType::kReferenceAck:  // listed so the switch stays exhaustive
      Drop(DropReason::kWrongType, DecodeResult::kOk, &header, now_ns, &action);
      break;
  }
  return action;
}

void ProtocolSession::HandleHello(const std::uint8_t* data, std::size_t size, PeerAddress from,
                                  std::int64_t now_ns, SessionAction* action) {
  HelloMessage hello;
  DecodeHello(data, size, &hello, settings_.key);  // cannot fail: no payload checks beyond the header
  const Header& h = hello.header;
  // A replayed HELLO of the peer's must not restart its live run (with a
  // key the HELLO is authentic, so its t_ns is the driver's clock).
  if (settings_.key && in_run_ && from == peer_ && run_live(now_ns) && h.t_ns <= t_ns_hello_) {
    ++counters_.replayed_hellos;
    action->drop = DropReason::kReplayedHello;
    return;
  }
  if (h.n_act != settings_.n_act) return RefuseHello(HelloRefusal::kWrongNAct, h, now_ns, action);
  // One tick (the run's): the planner's dt must be the driver's period.
  if (settings_.tick_s > 0.0 && !(PositiveFinite(hello.rate_hz) &&
                                  std::fabs(hello.rate_hz * settings_.tick_s - 1.0) <= 1e-9)) {
    hello_rate_ = hello.rate_hz;
    return RefuseHello(HelloRefusal::kWrongRate, h, now_ns, action);
  }
  // The run lease: while the peer's run is live, nobody else may open one.
  if (in_run_ && from != peer_ && run_live(now_ns))
    return RefuseHello(HelloRefusal::kBusy, h, now_ns, action);
  // A new run: new time base, new sequence baseline, new bad-sensor
  // episodes (a sensor still bad is reported again).
  ++counters_.hellos_accepted;
  in_run_ = true;
  peer_ = from;
  peer_rate_hz_ = hello.rate_hz;
  t_ns_hello_ = h.t_ns;
  lease_from_ns_ = now_ns;
  has_state_ = false;
  last_seq_ = 0;
  plant_time_s_ = 0.0;
  bad_mask_ = 0;
  unreported_mask_ = 0;
  held_back_episodes_ = 0;

  action->new_run = true;
  action->reply = SessionReply::kHello;
  action->hello.header.seq = h.seq;
  action->hello.header.n_act = static_cast<std::uint16_t>(settings_.n_act);
  action->hello.header.flags = 0;
  action->hello.header.t_ns = h.t_ns;
  action->hello.rate_hz = settings_.rate_hz;
}

void ProtocolSession::RefuseHello(HelloRefusal why, const Header& h, std::int64_t now_ns,
                                  SessionAction* action) {
  // The current run is left as it was. Each refusal kind has its own limiter:
  // a driver retrying HELLO still hears within a second, and a flood of
  // HELLOs from spoofed sources is not amplified into a flood of FAULTs.
  action->hello_refused = why;
  const bool busy = why == HelloRefusal::kBusy;
  ++(busy ? counters_.hellos_busy : counters_.hellos_rejected);
  if (why == HelloRefusal::kWrongRate) ++counters_.hellos_wrong_rate;
  if (!(busy ? busy_faults_ : hello_faults_).Allow(now_ns)) {
    ++(busy ? counters_.busy_faults_suppressed : counters_.hello_faults_suppressed);
    return;
  }
  char text[kMaxReasonLength + 1];
  int len;
  if (why == HelloRefusal::kWrongRate) {
    ++counters_.protocol_faults_sent;
    const double dt = settings_.tick_s;
    if (PositiveFinite(hello_rate_))
      len = std::snprintf(text, sizeof text,
                          "problem dt %g s but the run ticks at %g Hz (%g s): set horizon.dt: %g "
                          "or run the rig at %g Hz",
                          dt, hello_rate_, 1.0 / hello_rate_, 1.0 / hello_rate_, 1.0 / dt);
    else
      len = std::snprintf(text, sizeof text,
                          "HELLO rate_hz %g is not a positive rate; the problem ticks at %g Hz (dt %g s)",
                          hello_rate_, 1.0 / dt, dt);
    len = std::min(len, static_cast<int>(kMaxReasonLength));
  } else if (busy) {
    ++counters_.busy_faults_sent;
    len = std::snprintf(text, sizeof text,
                        "busy: another driver's run is live; retry HELLO every 0.25 s");
  } else {
    // The one n_act mismatch that is answered: the driver must learn what we expect.
    ++counters_.protocol_faults_sent;
    len = std::snprintf(text, sizeof text, "HELLO n_act %u, controller expects %d",
                        static_cast<unsigned>(h.n_act), settings_.n_act);
  }
  action->send_fault = true;
  action->fault = MakeFault(busy ? kFaultBusy : kFaultProtocolError, h.seq,
                            static_cast<std::uint16_t>(settings_.n_act), h.t_ns,
                            std::string_view(text, static_cast<std::size_t>(len)));
}

bool ProtocolSession::run_live(std::int64_t now_ns) const {
  return in_run_ && now_ns - lease_from_ns_ < settings_.lease_ns;
}

// Spec "Plausibility": a seq or t_ns far ahead of the run's would freeze the
// sequence tracking or end the run early; such a STATE counts as a drop.
bool ProtocolSession::Implausible(const Header& h) {
  if (has_state_ && SeqNewer(h.seq, last_seq_) && h.seq - last_seq_ > kMaxSeqJump) {
    ++counters_.implausible_seq;
    return true;
  }
  const std::uint64_t ref = has_state_ ? latest_.header.t_ns : t_ns_hello_;
  const std::uint64_t ahead = h.t_ns - ref;  // modular: "behind" is a huge value, tested below
  if (ahead < 0x8000000000000000ull && ahead > kMaxTimeJumpNs) {
    ++counters_.implausible_time;
    return true;
  }
  return false;
}

void ProtocolSession::HandleState(const std::uint8_t* data, std::size_t size, PeerAddress from,
                                  std::int64_t now_ns, SessionAction* action) {
  Header& h = scratch_.header;
  const DecodeResult r = DecodeState(data, size, &scratch_, settings_.key);
  // The header is authentic whenever the CRC passed, even if a valid byte
  // was bad; the rejection can then echo its seq.
  if (r != DecodeResult::kOk) {
    Drop(DropReason::kMalformed, r, r == DecodeResult::kBadValid ? &h : nullptr, now_ns, action,
         settings_.key == nullptr || r == DecodeResult::kBadValid);
    return;
  }
  if (!in_run_) return Drop(DropReason::kNoRun, DecodeResult::kOk, &h, now_ns, action);
  if (from != peer_) return Drop(DropReason::kOtherPeer, DecodeResult::kOk, &h, now_ns, action);
  if (h.n_act != settings_.n_act)
    return Drop(DropReason::kWrongNAct, DecodeResult::kOk, &h, now_ns, action);
  if (Implausible(h)) {
    action->drop = DropReason::kImplausible;  // counted by Implausible; never answered
    return;
  }
  lease_from_ns_ = now_ns;  // a valid STATE from the peer renews the lease

  if (!has_state_ || SeqNewer(h.seq, last_seq_)) {
    ++counters_.states_newer;
    has_state_ = true;
    last_seq_ = h.seq;
    latest_ = scratch_;
    // Signed difference: a STATE stamped before its HELLO gives t < 0, which
    // the max below ignores.
    const double t =
        static_cast<double>(static_cast<std::int64_t>(h.t_ns - t_ns_hello_)) * 1e-9;
    if (t > plant_time_s_) plant_time_s_ = t;
    action->state_advanced = true;
    UpdateBadSensors(latest_, now_ns, action);
  } else if (h.seq == last_seq_) {
    ++counters_.states_duplicate;
  } else {
    ++counters_.states_older;
  }
  // Newer, duplicate or older: always answered, with the command for the
  // newest accepted state; the header echoes the datagram answered.
  action->reply = SessionReply::kCommand;
  action->command_header.seq = h.seq;
  action->command_header.n_act = h.n_act;
  action->command_header.flags = bad_mask_ != 0 ? kCommandFlagSafeValue : 0;
  action->command_header.t_ns = h.t_ns;
  action->safe_mask = bad_mask_;
}

void ProtocolSession::UpdateBadSensors(const StateMessage& state, std::int64_t now_ns,
                                        SessionAction* action) {
  bool supply_bad = false;
  const std::uint64_t bad = BadSensorMask(state, state.header.n_act, &supply_bad);
  // An episode runs from an actuator's first bad STATE to its next good one;
  // only its start is reported, at most once per actuator per interval.
  // Starts the limit held back are counted (the next FAULT 1 says how many)
  // and stay pending while their episode lasts; one that ended needs no
  // report: the COMMAND flags carried it.
  const std::uint64_t started = bad & ~bad_mask_;
  bad_mask_ = bad;
  std::uint64_t ready = 0;
  for (std::uint64_t m = bad; m != 0; m &= m - 1) {
    const int i = __builtin_ctzll(m);
    const bool open = sensor_faults_[static_cast<std::size_t>(i)].Ready(now_ns);
    if (open) ready |= std::uint64_t{1} << i;
    if (!open && ((started >> i) & 1u)) {
      ++held_back_episodes_;
      ++counters_.bad_sensor_faults_suppressed;
    }
  }
  counters_.bad_sensor_episodes += static_cast<std::uint64_t>(PopCount(started));
  unreported_mask_ = (unreported_mask_ | started) & bad;
  const std::uint64_t report = unreported_mask_ & ready;
  if (report == 0) return;
  for (std::uint64_t m = report; m != 0; m &= m - 1)
    sensor_faults_[static_cast<std::size_t>(__builtin_ctzll(m))].Allow(now_ns);
  ++counters_.bad_sensor_faults_sent;
  action->send_fault = true;
  action->fault = MakeFault(kFaultBadSensor, state.header.seq, state.header.n_act,
                            state.header.t_ns, {});
  BadSensorReason(report, supply_bad, held_back_episodes_, &action->fault);
  held_back_episodes_ = 0;
  unreported_mask_ &= ~report;
}

Header ProtocolSession::ShutdownCommandHeader() const {
  Header h{MessageType::kCommand};
  h.seq = has_state_ ? latest_.header.seq : 0;
  h.t_ns = has_state_ ? latest_.header.t_ns : t_ns_hello_;
  h.n_act = static_cast<std::uint16_t>(settings_.n_act);
  h.flags = kCommandFlagSafeValue;
  return h;
}

FaultMessage ProtocolSession::ShutdownFault(std::string_view reason) const {
  return MakeFault(kFaultShutdown, has_state_ ? latest_.header.seq : 0,
                   static_cast<std::uint16_t>(settings_.n_act),
                   has_state_ ? latest_.header.t_ns : t_ns_hello_, reason);
}

void ProtocolSession::HandleFault(const std::uint8_t* data, std::size_t size, PeerAddress from,
                                  std::int64_t now_ns, SessionAction* action) {
  FaultMessage fault;
  DecodeFault(data, size, &fault, settings_.key);  // cannot fail: DecodeHeader checked reason_len
  // FAULTs are never answered (spec: no loops, no amplification), and only
  // the run's peer is listened to: a stranger's FAULT is counted and ignored.
  if (!in_run_ || from != peer_) {
    action->drop = DropReason::kOtherPeer;
    ++counters_.faults_other_peer;
    return;
  }
  if (fault.header.n_act != settings_.n_act)
    return Drop(DropReason::kWrongNAct, DecodeResult::kOk, &fault.header, now_ns, action, false);
  ++counters_.faults_received;
  last_fault_ = fault;
  action->fault_received = true;
}

void ProtocolSession::Drop(DropReason reason, DecodeResult decode, const Header* authentic,
                           std::int64_t now_ns, SessionAction* action, bool answer) {
  action->drop = reason;
  action->decode = decode;
  const char* what = "";
  switch (reason) {
    case DropReason::kMalformed:
      ++counters_.malformed[static_cast<std::size_t>(decode)];
      what = DecodeResultName(decode);
      break;
    case DropReason::kWrongType:
      ++counters_.wrong_type;
      what = "type not taken by the controller (HELLO, STATE, FAULT)";
      break;
    case DropReason::kNoRun:
      ++counters_.no_run;
      what = kNoRunReason.data();  // the driver's cue to reconnect (DriverLink)
      break;
    case DropReason::kOtherPeer:
      ++counters_.other_peer;
      what = "STATE from a source other than the run's peer";
      break;
    case DropReason::kWrongNAct:
      ++counters_.wrong_n_act;
      what = "n_act differs from the controller's";
      break;
    case DropReason::kImplausible:  // counted where detected, never answered
    case DropReason::kUnauthenticated:
    case DropReason::kReplayedHello:
    case DropReason::kNone:
      return;
  }
  if (!answer) return;
  // One limit across all drop reasons and sources (spec: one per second).
  if (!drop_faults_.Allow(now_ns)) {
    ++counters_.protocol_faults_suppressed;
    return;
  }
  ++counters_.protocol_faults_sent;
  char text[kMaxReasonLength + 1];
  const int len = std::snprintf(text, sizeof text, "dropped: %s", what);
  action->send_fault = true;
  action->fault = MakeFault(
      kFaultProtocolError, authentic ? authentic->seq : 0,
      static_cast<std::uint16_t>(settings_.n_act), authentic ? authentic->t_ns : 0,
      std::string_view(text, std::min(static_cast<std::size_t>(len), kMaxReasonLength)));
}

DriverLink::DriverLink(const DriverLinkSettings& settings) : settings_(settings) {
  if (settings.hello_interval_ns <= 0 || settings.busy_retry_ns <= 0 ||
      settings.reconnect_after_ticks < 1)
    throw std::invalid_argument(
        "DriverLink: HELLO intervals must be > 0 and reconnect_after_ticks >= 1");
}

bool DriverLink::reconnecting() const {
  return connected_ && (no_run_fault_ || unserved_ticks_ >= settings_.reconnect_after_ticks);
}

bool DriverLink::HelloDue(std::int64_t now_ns) const {
  if (!connected_) return !any_sent_ || now_ns >= next_hello_ns_;
  if (!reconnecting()) return false;
  return !in_episode_ || now_ns - last_hello_ns_ >= settings_.hello_interval_ns;
}

void DriverLink::HelloSent(std::uint32_t seq, std::int64_t now_ns) {
  if (!in_episode_) episode_first_seq_ = seq;
  in_episode_ = true;
  any_sent_ = true;
  next_seq_ = seq + 1;
  last_hello_ns_ = now_ns;
  // Once told "busy" while opening, keep retrying at the busy rate: the
  // controller rate-limits its FAULT 5s, so most retries hear nothing.
  next_hello_ns_ = now_ns + (busy_while_opening_ ? settings_.busy_retry_ns : settings_.hello_interval_ns);
}

bool DriverLink::OnHelloReply(std::uint32_t seq) {
  // Ours are episode_first_seq_ .. next_seq_ - 1 (serial arithmetic).
  if (!in_episode_ || seq - episode_first_seq_ >= next_seq_ - episode_first_seq_) return false;
  if (connected_) ++reconnects_;
  connected_ = true;
  busy_while_opening_ = false;
  in_episode_ = false;
  no_run_fault_ = false;
  shutdown_ = false;
  unserved_ticks_ = 0;
  return true;
}

bool DriverLink::OnFault(const FaultMessage& fault, std::int64_t now_ns) {
  switch (fault.code) {
    case kFaultBusy:
      ++busy_;
      // Opening: try again sooner than the no-reply retry. Reconnecting
      // keeps its 0.5 s limit.
      if (!connected_) {
        busy_while_opening_ = true;
        next_hello_ns_ = std::min(next_hello_ns_, now_ns + settings_.busy_retry_ns);
      }
      return false;
    case kFaultProtocolError:
      if (connected_ && fault.Reason().find(kNoRunReason) != std::string_view::npos)
        no_run_fault_ = true;
      return false;
    case kFaultShutdown:
      shutdown_ = true;
      return true;
    default: return false;
  }
}

void DriverLink::OnTick(bool commanded) {
  if (commanded) {
    unserved_ticks_ = 0;
    no_run_fault_ = false;
    in_episode_ = false;
    return;
  }
  if (unserved_ticks_ < settings_.reconnect_after_ticks) ++unserved_ticks_;
}

}  // namespace pneuma
