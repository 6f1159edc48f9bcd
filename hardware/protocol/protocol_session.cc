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

// Reason text of a FAULT 1 naming the actuators whose episode just began.
// Written into a stack buffer: the reply path does not allocate.
void BadSensorReason(std::uint64_t new_mask, bool supply_bad, FaultMessage* fault) {
  char text[kMaxReasonLength + 1];
  int len = std::snprintf(text, sizeof text, "bad sensor data%s; actuators",
                          supply_bad ? " (p_c or p_r not finite and positive)" : "");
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
  }
  return "unknown";
}

std::uint64_t SessionCounters::Dropped() const {
  std::uint64_t n = wrong_type + no_run + other_peer + wrong_n_act + faults_other_peer;
  for (std::uint64_t m : malformed) n += m;
  return n;
}

ProtocolSession::ProtocolSession(const SessionSettings& settings)
    : settings_(settings),
      drop_faults_(settings.protocol_fault_interval_ns),
      hello_faults_(settings.hello_fault_interval_ns),
      sensor_faults_(settings.sensor_fault_interval_ns) {
  if (settings.n_act < 1 || settings.n_act > kMaxActuators)
    throw std::invalid_argument("ProtocolSession: n_act must be in 1..64, got " +
                                std::to_string(settings.n_act));
  if (!PositiveFinite(settings.rate_hz))
    throw std::invalid_argument("ProtocolSession: rate_hz must be finite and positive");
  if (settings.protocol_fault_interval_ns < 0 || settings.hello_fault_interval_ns < 0 ||
      settings.sensor_fault_interval_ns < 0)
    throw std::invalid_argument("ProtocolSession: FAULT rate-limit intervals must be >= 0");
}

SessionAction ProtocolSession::Handle(const std::uint8_t* data, std::size_t size,
                                      PeerAddress from, std::int64_t now_ns) {
  SessionAction action;
  action.to = from;
  // DecodeHeader learns the type; the typed decoder then repeats the framing
  // checks (one more CRC over <= 1648 bytes, about a microsecond) in
  // exchange for decoders that cannot be called on an unchecked header.
  Header header;
  const DecodeResult r = DecodeHeader(data, size, &header);
  if (r != DecodeResult::kOk) {
    Drop(DropReason::kMalformed, r, nullptr, now_ns, &action);
    return action;
  }
  switch (header.type) {
    case MessageType::kHello: HandleHello(data, size, from, now_ns, &action); break;
    case MessageType::kState: HandleState(data, size, from, now_ns, &action); break;
    case MessageType::kFault: HandleFault(data, size, from, now_ns, &action); break;
    case MessageType::kCommand:
      Drop(DropReason::kWrongType, DecodeResult::kOk, &header, now_ns, &action);
      break;
  }
  return action;
}

void ProtocolSession::HandleHello(const std::uint8_t* data, std::size_t size, PeerAddress from,
                                  std::int64_t now_ns, SessionAction* action) {
  HelloMessage hello;
  DecodeHello(data, size, &hello);  // cannot fail: HELLO has no payload checks beyond the header
  const Header& h = hello.header;
  if (h.n_act != settings_.n_act) {
    // The one n_act mismatch that is answered: the driver must learn what we
    // expect. Rate-limited on its own limiter (a driver retrying HELLO still
    // hears within a second; a flood of HELLOs from spoofed sources is not
    // amplified into a flood of FAULTs). The current run is left as it was.
    ++counters_.hellos_rejected;
    if (!hello_faults_.Allow(now_ns)) {
      ++counters_.hello_faults_suppressed;
      return;
    }
    ++counters_.protocol_faults_sent;
    char text[96];
    const int len = std::snprintf(text, sizeof text, "HELLO n_act %u, controller expects %d",
                                  static_cast<unsigned>(h.n_act), settings_.n_act);
    action->send_fault = true;
    action->fault = MakeFault(kFaultProtocolError, h.seq,
                              static_cast<std::uint16_t>(settings_.n_act), h.t_ns,
                              std::string_view(text, static_cast<std::size_t>(len)));
    return;
  }
  // A new run, whoever sends it: new time base, new sequence baseline, new
  // bad-sensor episodes (a sensor still bad is reported again).
  ++counters_.hellos_accepted;
  in_run_ = true;
  peer_ = from;
  peer_rate_hz_ = hello.rate_hz;
  t_ns_hello_ = h.t_ns;
  has_state_ = false;
  last_seq_ = 0;
  plant_time_s_ = 0.0;
  bad_mask_ = 0;
  unreported_mask_ = 0;

  action->new_run = true;
  action->reply = SessionReply::kHello;
  action->hello.header.seq = h.seq;
  action->hello.header.n_act = static_cast<std::uint16_t>(settings_.n_act);
  action->hello.header.flags = 0;
  action->hello.header.t_ns = h.t_ns;
  action->hello.rate_hz = settings_.rate_hz;
}

void ProtocolSession::HandleState(const std::uint8_t* data, std::size_t size, PeerAddress from,
                                  std::int64_t now_ns, SessionAction* action) {
  Header& h = scratch_.header;
  const DecodeResult r = DecodeState(data, size, &scratch_);
  // The header is authentic whenever the CRC passed, even if a valid byte
  // was bad; the rejection can then echo its seq.
  if (r != DecodeResult::kOk) {
    Drop(DropReason::kMalformed, r, r == DecodeResult::kBadValid ? &h : nullptr, now_ns, action);
    return;
  }
  if (!in_run_) return Drop(DropReason::kNoRun, DecodeResult::kOk, &h, now_ns, action);
  if (from != peer_) return Drop(DropReason::kOtherPeer, DecodeResult::kOk, &h, now_ns, action);
  if (h.n_act != settings_.n_act)
    return Drop(DropReason::kWrongNAct, DecodeResult::kOk, &h, now_ns, action);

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
  // only its start is reported. Starts the rate limit held back stay
  // pending while their episode lasts (one that ended needs no report: the
  // COMMAND flags carried it).
  const std::uint64_t started = bad & ~bad_mask_;
  bad_mask_ = bad;
  counters_.bad_sensor_episodes += static_cast<std::uint64_t>(PopCount(started));
  unreported_mask_ = (unreported_mask_ | started) & bad;
  if (unreported_mask_ == 0) return;
  if (!sensor_faults_.Ready(now_ns)) {
    // Count each held-back FAULT once, when its episodes begin, not per tick.
    if (started != 0) ++counters_.bad_sensor_faults_suppressed;
    return;
  }
  sensor_faults_.Allow(now_ns);
  ++counters_.bad_sensor_faults_sent;
  action->send_fault = true;
  action->fault = MakeFault(kFaultBadSensor, state.header.seq, state.header.n_act,
                            state.header.t_ns, {});
  BadSensorReason(unreported_mask_, supply_bad, &action->fault);
  unreported_mask_ = 0;
}

void ProtocolSession::HandleFault(const std::uint8_t* data, std::size_t size, PeerAddress from,
                                  std::int64_t now_ns, SessionAction* action) {
  FaultMessage fault;
  DecodeFault(data, size, &fault);  // cannot fail: DecodeHeader checked reason_len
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
      what = "STATE before HELLO";
      break;
    case DropReason::kOtherPeer:
      ++counters_.other_peer;
      what = "STATE from a source other than the run's peer";
      break;
    case DropReason::kWrongNAct:
      ++counters_.wrong_n_act;
      what = "n_act differs from the controller's";
      break;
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

}  // namespace pneuma
