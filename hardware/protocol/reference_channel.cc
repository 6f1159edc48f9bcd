#include "pneuma/hardware/protocol/reference_channel.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace pneuma {
namespace {

bool FinitePositive(double x) { return std::isfinite(x) && x > 0.0; }

bool PressureOk(double p) { return p > 0.0 && p <= kMaxReferencePressurePa; }

// The first value of m that breaks a rule, described into text; false when none.
bool FindBadValue(const ReferenceMessage& m, int n_act, char* text, std::size_t capacity) {
  const bool torque = m.mode == kReferenceModeTorque;
  for (int k = 0; k < m.n_points; ++k) {
    for (int c = 0; c < n_act; ++c) {
      const double x = m.values[static_cast<std::size_t>(k) * n_act + c];
      if (!std::isfinite(x)) {
        std::snprintf(text, capacity, "REFERENCE point %d channel %d: value not finite", k, c);
        return true;
      }
      if (torque && c % 2 == 0) {
        if (std::fabs(x) > kMaxReferenceTorqueNm) {
          std::snprintf(text, capacity, "REFERENCE point %d joint %d: torque %g N m outside [-100, 100]", k,
                        c / 2, x);
          return true;
        }
      } else if (!PressureOk(x)) {
        std::snprintf(text, capacity, "REFERENCE point %d %s %d: pressure %g Pa outside (0, 2e6]", k,
                      torque ? "joint" : "actuator", torque ? c / 2 : c, x);
        return true;
      }
    }
  }
  return false;
}

}  // namespace

const char* ReferenceVerdictName(ReferenceVerdict verdict) {
  switch (verdict) {
    case ReferenceVerdict::kDropped: return "dropped";
    case ReferenceVerdict::kAccepted: return "accepted";
    case ReferenceVerdict::kRepeated: return "repeated";
    case ReferenceVerdict::kInvalid: return "invalid";
    case ReferenceVerdict::kBusy: return "busy";
  }
  return "unknown";
}

ReferenceChannel::ReferenceChannel(const ReferenceChannelSettings& settings)
    : settings_(settings), drop_faults_(settings.drop_fault_interval_ns) {
  if (settings.n_act < 1 || settings.n_act > kMaxActuators)
    throw std::invalid_argument("ReferenceChannel: n_act must be in 1..64, got " + std::to_string(settings.n_act));
  if (settings.lease_ns <= 0) throw std::invalid_argument("ReferenceChannel: the commander lease must be > 0");
  if (settings.drop_fault_interval_ns < 0)
    throw std::invalid_argument("ReferenceChannel: the FAULT rate-limit interval must be >= 0");
}

bool ReferenceChannel::commander_live(std::int64_t now_ns) const {
  return has_holder_ && now_ns - lease_from_ns_ < settings_.lease_ns;
}

bool ReferenceChannel::Validate(const ReferenceMessage& m, int n_act, char* text, std::size_t capacity) {
  if (m.mode != kReferenceModePressure && m.mode != kReferenceModeTorque) {
    std::snprintf(text, capacity, "REFERENCE mode %u: expected 1 (pressure) or 2 (joint torque)",
                  static_cast<unsigned>(m.mode));
    return false;
  }
  if (m.mode == kReferenceModeTorque && n_act % 2 != 0) {
    std::snprintf(text, capacity, "REFERENCE mode 2 (joint torque) needs an even n_act, controller has %d", n_act);
    return false;
  }
  if (m.n_points < 1 || m.n_points > kMaxReferencePoints) {
    std::snprintf(text, capacity, "REFERENCE n_points %u: expected 1..4096", static_cast<unsigned>(m.n_points));
    return false;
  }
  if (!std::isfinite(m.t_start)) {
    std::snprintf(text, capacity, "REFERENCE t_start not finite (negative: now)");
    return false;
  }
  // The spec asks dt > 0 even for one point (where its value is unused).
  if (!FinitePositive(m.dt)) {
    std::snprintf(text, capacity, "REFERENCE dt %g s: expected a finite spacing > 0", m.dt);
    return false;
  }
  return !FindBadValue(m, n_act, text, capacity);
}

ReferenceAction ReferenceChannel::Handle(const std::uint8_t* data, std::size_t size, PeerAddress from,
                                         std::int64_t now_ns, const ReferenceRunView& run) {
  ReferenceAction action;
  action.to = from;
  Header header;
  const DecodeResult r = DecodeReferenceHeader(data, size, &header, settings_.key);
  if (r == DecodeResult::kUnauthenticated) {
    ++counters_.unauthenticated;  // never answered: its source is unknown
    action.decode = r;
    return action;
  }
  if (r != DecodeResult::kOk) {
    ++counters_.malformed;
    Drop(r, nullptr, now_ns, &action);
    return action;
  }
  if (header.type != MessageType::kReference) {
    ++counters_.wrong_type;
    // A FAULT is never answered (no FAULT ping-pong between two ends).
    if (header.type != MessageType::kFault) Drop(DecodeResult::kOk, &header, now_ns, &action);
    return action;
  }
  DecodeReference(data, size, &scratch_, settings_.key);  // cannot fail: the framing passed
  const Header& h = scratch_.header;
  char text[kMaxReasonLength + 1];
  if (commander_live(now_ns) && from != holder_) {
    std::snprintf(text, sizeof text, "busy: another commander holds the reference channel (live < 1 s)");
    Refuse(ReferenceVerdict::kBusy, kFaultBusy, h, text, &action);
    return action;
  }
  if (h.n_act != settings_.n_act) {
    std::snprintf(text, sizeof text, "REFERENCE n_act %u, controller expects %d", static_cast<unsigned>(h.n_act),
                  settings_.n_act);
    Refuse(ReferenceVerdict::kInvalid, kFaultProtocolError, h, text, &action);
    return action;
  }
  // The holder's retransmission or a stale datagram: the last ACK and no
  // change at all, not even to the lease (a replay cannot keep it alive).
  if (has_holder_ && from == holder_ && has_seq_ && !SeqNewer(h.seq, last_seq_)) {
    ++counters_.repeated;
    action.verdict = ReferenceVerdict::kRepeated;
    action.send_ack = true;
    action.ack = last_ack_;
    return action;
  }
  if (!Validate(scratch_, settings_.n_act, text, sizeof text)) {
    Refuse(ReferenceVerdict::kInvalid, kFaultProtocolError, h, text, &action);
    return action;
  }
  Accept(run, now_ns, from, &action);
  return action;
}

void ReferenceChannel::Accept(const ReferenceRunView& run, std::int64_t now_ns, PeerAddress from,
                              ReferenceAction* action) {
  if (!has_holder_ || from != holder_) {
    ++counters_.commanders;
    has_holder_ = true;
    holder_ = from;
  }
  lease_from_ns_ = now_ns;
  has_seq_ = true;
  last_seq_ = scratch_.header.seq;
  ++counters_.accepted;
  // "now": the plant time at receipt; before any run the next run's origin.
  if (scratch_.t_start < 0.0) scratch_.t_start = run.in_run ? run.plant_time : 0.0;
  accepted_ = scratch_;
  ReferenceAckMessage& ack = last_ack_;
  ack.header.seq = scratch_.header.seq;
  ack.header.n_act = static_cast<std::uint16_t>(settings_.n_act);
  ack.header.flags = 0;
  ack.header.t_ns = static_cast<std::uint64_t>(now_ns);
  ack.t_plant = run.in_run ? run.plant_time : -1.0;
  ack.t_start = scratch_.t_start;
  action->verdict = ReferenceVerdict::kAccepted;
  action->send_ack = true;
  action->ack = ack;
}

void ReferenceChannel::Refuse(ReferenceVerdict verdict, std::uint32_t code, const Header& h, const char* text,
                              ReferenceAction* action) {
  ++(verdict == ReferenceVerdict::kBusy ? counters_.busy : counters_.invalid);
  ++counters_.faults_sent;
  action->verdict = verdict;
  action->send_fault = true;
  action->fault = MakeFault(code, h.seq, static_cast<std::uint16_t>(settings_.n_act), h.t_ns, text);
}

void ReferenceChannel::Drop(DecodeResult decode, const Header* authentic, std::int64_t now_ns,
                            ReferenceAction* action) {
  action->verdict = ReferenceVerdict::kDropped;
  action->decode = decode;
  // With a key nothing unauthenticated is answered (an undecodable datagram
  // has no checked tag); without one, one FAULT 4 per interval.
  if (settings_.key != nullptr && authentic == nullptr) return;
  if (!drop_faults_.Allow(now_ns)) {
    ++counters_.faults_suppressed;
    return;
  }
  ++counters_.faults_sent;
  char text[kMaxReasonLength + 1];
  if (authentic)
    std::snprintf(text, sizeof text, "reference endpoint: type %u dropped (takes REFERENCE only)",
                  static_cast<unsigned>(authentic->type));
  else
    std::snprintf(text, sizeof text, "reference endpoint: datagram dropped (%s)", DecodeResultName(decode));
  action->send_fault = true;
  action->fault = MakeFault(kFaultProtocolError, authentic ? authentic->seq : 0,
                            static_cast<std::uint16_t>(settings_.n_act), authentic ? authentic->t_ns : 0, text);
}

}  // namespace pneuma
