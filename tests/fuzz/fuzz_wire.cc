// Wire protocol v1: every decoder on the raw bytes and on the bytes with
// their CRC resealed (so mutations get past the checksum to the deeper
// checks), without a key and with the fuzz key (bytes 0..31; the seeds
// named *_auth.bin carry its tag), then the controller's session on a
// short scripted exchange, unkeyed and keyed, and the reference channel
// (REFERENCE, REFERENCE_ACK: docs/reference-channel.md) the same way.
// Invariants: at most one typed decoder accepts a datagram and only if the
// header decoder does; an accepted datagram re-encodes to the same bytes;
// every reply the session asks for encodes.
#include <algorithm>
#include <array>
#include <cstring>
#include <memory>
#include <vector>

#include "pneuma/hardware/protocol/protocol_session.h"
#include "pneuma/hardware/protocol/reference_channel.h"
#include "pneuma/hardware/protocol/wire_protocol.h"
#include "tests/fuzz/fuzz_targets.h"

namespace pneuma::fuzz {
namespace {

const AuthKey& FuzzKey() {
  static const AuthKey key = [] {
    std::uint8_t secret[32];
    for (int i = 0; i < 32; ++i) secret[i] = static_cast<std::uint8_t>(i);
    return MakeAuthKey(secret, sizeof secret);
  }();
  return key;
}

template <class Msg, class Enc>
void ExpectReencodes(const Msg& m, Enc encode, const std::uint8_t* data, std::size_t size, const AuthKey* key) {
  std::array<std::uint8_t, kMaxWireDatagramSize> out{};
  const std::size_t n = encode(m, out.data(), out.size(), key);
  FuzzCheck(n == size && std::equal(data, data + size, out.begin()), "an accepted datagram re-encodes to its bytes");
}

void DecodeAll(const std::uint8_t* data, std::size_t size, const AuthKey* key) {
  Header header;
  StateMessage s;
  CommandMessage c;
  HelloMessage h;
  FaultMessage f;
  const DecodeResult r = DecodeHeader(data, size, &header, key);
  const DecodeResult rs = DecodeState(data, size, &s, key);
  const DecodeResult rc = DecodeCommand(data, size, &c, key);
  const DecodeResult rh = DecodeHello(data, size, &h, key);
  const DecodeResult rf = DecodeFault(data, size, &f, key);
  for (DecodeResult x : {r, rs, rc, rh, rf})
    FuzzCheck(static_cast<std::size_t>(x) < kDecodeResultCount, "decode result in range");
  const int oks = (rs == DecodeResult::kOk) + (rc == DecodeResult::kOk) + (rh == DecodeResult::kOk) +
                  (rf == DecodeResult::kOk);
  FuzzCheck(oks <= 1, "at most one typed decoder accepts a datagram");
  FuzzCheck(oks == 0 || r == DecodeResult::kOk, "a typed accept implies a header accept");
  if (rs == DecodeResult::kOk) ExpectReencodes(s, EncodeState, data, size, key);
  if (rc == DecodeResult::kOk) ExpectReencodes(c, EncodeCommand, data, size, key);
  if (rh == DecodeResult::kOk) ExpectReencodes(h, EncodeHello, data, size, key);
  if (rf == DecodeResult::kOk) {
    ExpectReencodes(f, EncodeFault, data, size, key);
    FuzzCheck(f.Reason().size() <= kMaxReasonLength, "a FAULT reason within its cap");
  }
}

// The reference endpoint's decoders: REFERENCE and its ACK accept only
// where the driver link's header decoder refuses, and re-encode exactly.
void DecodeReferenceTypes(const std::uint8_t* data, std::size_t size, const AuthKey* key) {
  static ReferenceMessage ref;  // 65 kB: not on the stack
  ReferenceAckMessage ack;
  Header h, link;
  const DecodeResult rh = DecodeReferenceHeader(data, size, &h, key);
  const DecodeResult rr = DecodeReference(data, size, &ref, key);
  const DecodeResult ra = DecodeReferenceAck(data, size, &ack, key);
  FuzzCheck(!(rr == DecodeResult::kOk && ra == DecodeResult::kOk), "at most one reference decoder accepts");
  if (rr != DecodeResult::kOk && ra != DecodeResult::kOk) return;
  FuzzCheck(rh == DecodeResult::kOk, "a reference accept implies a reference header accept");
  FuzzCheck(DecodeHeader(data, size, &link, key) == DecodeResult::kBadType, "types 5 and 6 stay off the driver link");
  static std::vector<std::uint8_t> out(kMaxReferenceWireSize);
  const std::size_t n = rr == DecodeResult::kOk ? EncodeReference(ref, out.data(), out.size(), key)
                                                : EncodeReferenceAck(ack, out.data(), out.size(), key);
  FuzzCheck(n == size && std::equal(data, data + size, out.begin()), "an accepted REFERENCE / ACK re-encodes");
}

// The commander's channel: the datagram from one commander, twice, then
// from another; every reply encodes, nothing unauthenticated is answered.
void RunReferenceChannel(const std::vector<std::uint8_t>& sealed, const AuthKey* key) {
  int n_act = 1;
  if (sealed.size() >= 14) n_act = 1 + (sealed[12] | (sealed[13] << 8)) % kMaxActuators;
  ReferenceChannelSettings settings;
  settings.n_act = n_act;
  settings.key = key;
  auto channel = std::make_unique<ReferenceChannel>(settings);  // 130 kB: not on the stack
  const PeerAddress a{kLoopbackIp, 47101}, b{kLoopbackIp, 47102};
  std::array<std::uint8_t, kMaxWireDatagramSize> out{};
  std::int64_t now = 0;
  for (const PeerAddress& from : {a, a, b}) {
    const ReferenceAction r = channel->Handle(sealed.data(), sealed.size(), from, now += 1000, {true, 1.0});
    if (r.send_ack) FuzzCheck(EncodeReferenceAck(r.ack, out.data(), out.size(), key) > 0, "the ACK encodes");
    if (r.send_fault) FuzzCheck(EncodeFault(r.fault, out.data(), out.size(), key) > 0, "the FAULT encodes");
    if (r.verdict == ReferenceVerdict::kAccepted)
      FuzzCheck(channel->accepted().t_start >= 0.0 && channel->accepted().n_points >= 1,
                "an accepted REFERENCE is valid");
    if (key && r.decode == DecodeResult::kUnauthenticated)
      FuzzCheck(!r.send_ack && !r.send_fault, "an unauthenticated REFERENCE is never answered");
  }
}

void CheckAction(const SessionAction& a, const AuthKey* key) {
  std::array<std::uint8_t, kMaxWireDatagramSize> out{};
  if (a.reply == SessionReply::kHello)
    FuzzCheck(EncodeHello(a.hello, out.data(), out.size(), key) > 0, "the session's HELLO reply encodes");
  if (a.reply == SessionReply::kCommand) {
    CommandMessage cmd;
    cmd.header = a.command_header;
    FuzzCheck(EncodeCommand(cmd, out.data(), out.size(), key) > 0, "the session's COMMAND header encodes");
  }
  if (a.send_fault) FuzzCheck(EncodeFault(a.fault, out.data(), out.size(), key) > 0, "the session's FAULT encodes");
  if (key) FuzzCheck(a.drop != DropReason::kUnauthenticated || (!a.send_fault && a.reply == SessionReply::kNone),
                     "an unauthenticated datagram is never answered");
}

// The session: the datagram before any HELLO, then after a valid HELLO
// from the same peer (twice: newer, then duplicate), then from another peer.
void RunSession(const std::vector<std::uint8_t>& raw, const std::vector<std::uint8_t>& sealed, const AuthKey* key) {
  int n_act = 1;
  if (raw.size() >= 14) n_act = 1 + (raw[12] | (raw[13] << 8)) % kMaxActuators;
  SessionSettings settings;
  settings.n_act = n_act;
  settings.key = key;
  ProtocolSession session(settings);
  const PeerAddress peer{kLoopbackIp, 47001}, other{kLoopbackIp, 47002};
  std::int64_t now = 0;
  CheckAction(session.Handle(sealed.data(), sealed.size(), peer, now += 1000), key);
  HelloMessage hello;
  hello.header.n_act = static_cast<std::uint16_t>(n_act);
  hello.header.t_ns = 1;
  hello.rate_hz = 200.0;
  std::array<std::uint8_t, kMaxWireDatagramSize> hello_bytes{};
  const std::size_t hn = EncodeHello(hello, hello_bytes.data(), hello_bytes.size(), key);
  FuzzCheck(hn > 0, "a valid HELLO encodes");
  CheckAction(session.Handle(hello_bytes.data(), hn, peer, now += 1000), key);
  for (const std::vector<std::uint8_t>* b : {&sealed, &sealed, &raw})
    CheckAction(session.Handle(b->data(), b->size(), peer, now += 1000), key);
  CheckAction(session.Handle(sealed.data(), sealed.size(), other, now += 1000), key);
}

}  // namespace

int FuzzWire(const std::uint8_t* data, std::size_t size) {
  // The bytes as received; a copy so the decoders see exactly `size` bytes
  // in their own allocation (ASan catches any read past the end).
  std::vector<std::uint8_t> raw(data, data + size);
  DecodeAll(raw.data(), raw.size(), nullptr);
  DecodeAll(raw.data(), raw.size(), &FuzzKey());
  std::vector<std::uint8_t> sealed = raw;
  if (sealed.size() >= kHeaderSize) WriteDatagramCrc(sealed.data(), sealed.size());
  DecodeAll(sealed.data(), sealed.size(), nullptr);
  // Keyed: the CRC and the tag resealed over all but the last 16 bytes, so
  // mutations reach the checks behind authentication.
  std::vector<std::uint8_t> tagged = raw;
  if (tagged.size() >= kHeaderSize + kAuthTagSize)
    SealDatagram(tagged.data(), tagged.size() - kAuthTagSize, tagged.size(), &FuzzKey());
  DecodeAll(tagged.data(), tagged.size(), &FuzzKey());
  for (const std::vector<std::uint8_t>* b : {&raw, &sealed}) DecodeReferenceTypes(b->data(), b->size(), nullptr);
  DecodeReferenceTypes(tagged.data(), tagged.size(), &FuzzKey());
  RunSession(raw, sealed, nullptr);
  RunSession(raw, tagged, &FuzzKey());
  RunReferenceChannel(sealed, nullptr);
  RunReferenceChannel(tagged, &FuzzKey());
  return 0;
}

}  // namespace pneuma::fuzz
