// Wire protocol v1: byte layout, CRC, round trips and every rejection reason
// of the spec's Validity section.
#include "pneuma/hardware/protocol/wire_protocol.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace pneuma {
namespace {

using Bytes = std::vector<std::uint8_t>;

Header RandomHeader(std::mt19937_64& rng, int n_act) {
  Header h;
  h.seq = static_cast<std::uint32_t>(rng());
  h.n_act = static_cast<std::uint16_t>(n_act);
  h.flags = static_cast<std::uint16_t>(rng() & 3u);
  h.t_ns = rng();
  return h;
}

double RandomDouble(std::mt19937_64& rng) {
  return std::uniform_real_distribution<double>(-1e6, 1e6)(rng);
}

StateMessage RandomState(std::mt19937_64& rng, int n_act) {
  StateMessage m;
  m.header = RandomHeader(rng, n_act);
  m.header.type = MessageType::kState;
  m.p_c = RandomDouble(rng);
  m.p_r = RandomDouble(rng);
  for (int i = 0; i < n_act; ++i) {
    m.p[i] = RandomDouble(rng);
    m.v[i] = RandomDouble(rng);
    m.v_dot[i] = RandomDouble(rng);
    m.valid[i] = (rng() & 1u) != 0;
  }
  return m;
}

CommandMessage RandomCommand(std::mt19937_64& rng, int n_act) {
  CommandMessage m;
  m.header = RandomHeader(rng, n_act);
  m.header.type = MessageType::kCommand;
  m.policy_age_ns = rng();
  for (int i = 0; i < n_act; ++i) m.u[i] = RandomDouble(rng);
  return m;
}

template <class Msg, class Encode>
Bytes EncodeToBytes(const Msg& m, Encode encode) {
  Bytes out(kMaxDatagramSize);
  const std::size_t n = encode(m, out.data(), out.size(), nullptr);
  out.resize(n);
  return out;
}

Bytes Hello(std::uint32_t seq = 1, int n_act = 2) {
  HelloMessage m;
  m.header.seq = seq;
  m.header.n_act = static_cast<std::uint16_t>(n_act);
  m.rate_hz = 100.0;
  return EncodeToBytes(m, EncodeHello);
}

void Put16(Bytes& b, std::size_t off, std::uint16_t x) {
  b[off] = static_cast<std::uint8_t>(x);
  b[off + 1] = static_cast<std::uint8_t>(x >> 8);
}
void Put32(Bytes& b, std::size_t off, std::uint32_t x) {
  for (int i = 0; i < 4; ++i) b[off + i] = static_cast<std::uint8_t>(x >> (8 * i));
}
void PutF64(Bytes& b, std::size_t off, double x) {
  std::uint64_t bits;
  std::memcpy(&bits, &x, 8);
  for (int i = 0; i < 8; ++i) b[off + i] = static_cast<std::uint8_t>(bits >> (8 * i));
}
void Reseal(Bytes& b) { WriteDatagramCrc(b.data(), b.size()); }

DecodeResult HeaderResult(const Bytes& b) {
  Header h;
  return DecodeHeader(b.data(), b.size(), &h);
}

// ---- CRC and byte layout ----

TEST(WireProtocol, Crc32MatchesZlibCheckValue) {
  // zlib's published check value for CRC-32/IEEE.
  const char* check = "123456789";
  EXPECT_EQ(Crc32(reinterpret_cast<const std::uint8_t*>(check), 9), 0xCBF43926u);
  EXPECT_EQ(Crc32(nullptr, 0), 0u);
}

TEST(WireProtocol, HelloByteLayoutMatchesSpec) {
  HelloMessage m;
  m.header.seq = 0x01020304u;
  m.header.n_act = 2;
  m.header.t_ns = 0x1122334455667788ull;
  m.rate_hz = 100.0;
  const Bytes b = EncodeToBytes(m, EncodeHello);
  // Built by hand from the spec table (Python struct '<IHHIHHQII' + '<d').
  const Bytes expected = {
      'P',  'N',  'M',  '1',                           // magic 0x314D4E50
      0x01, 0x00,                                      // version 1
      0x03, 0x00,                                      // type HELLO
      0x04, 0x03, 0x02, 0x01,                          // seq
      0x02, 0x00,                                      // n_act
      0x00, 0x00,                                      // flags
      0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11,  // t_ns
      0x08, 0x00, 0x00, 0x00,                          // payload_len
      0xCC, 0x0F, 0x7F, 0x0B,                          // crc32 0x0B7F0FCC
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x59, 0x40,  // rate_hz 100.0
  };
  EXPECT_EQ(b, expected);
}

TEST(WireProtocol, FaultByteLayoutMatchesSpec) {
  const FaultMessage m = MakeFault(3, 7, 1, 5, "ok");
  const Bytes b = EncodeToBytes(m, EncodeFault);
  const Bytes expected = {
      'P',  'N',  'M',  '1',  0x01, 0x00, 0x04, 0x00, 0x07, 0x00, 0x00, 0x00, 0x01, 0x00,
      0x00, 0x00, 0x05, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x08, 0x00, 0x00, 0x00,
      0xE3, 0x3D, 0x6C, 0x16,                          // crc32 0x166C3DE3
      0x03, 0x00, 0x00, 0x00,                          // code
      0x02, 0x00,                                      // reason_len
      'o',  'k',
  };
  EXPECT_EQ(b, expected);
}

TEST(WireProtocol, StateAndCommandFieldOffsets) {
  StateMessage s;
  s.header.n_act = 2;
  s.p_c = 6e5;
  s.p_r = 1e5;
  s.p[1] = 2.5e5;
  s.v[1] = 3e-5;
  s.v_dot[1] = -1e-4;
  s.valid[1] = true;
  const Bytes b = EncodeToBytes(s, EncodeState);
  ASSERT_EQ(b.size(), 32u + 16u + 25u * 2u);
  auto f64_at = [&](std::size_t off) {
    std::uint64_t bits = 0;
    for (int i = 7; i >= 0; --i) bits = (bits << 8) | b[off + i];
    double x;
    std::memcpy(&x, &bits, 8);
    return x;
  };
  EXPECT_EQ(b[24], 16 + 50);  // payload_len low byte
  EXPECT_EQ(f64_at(32), 6e5);
  EXPECT_EQ(f64_at(40), 1e5);
  EXPECT_EQ(b[48 + 24], 0);  // actuator 0 valid
  EXPECT_EQ(f64_at(48 + 25), 2.5e5);
  EXPECT_EQ(f64_at(48 + 33), 3e-5);
  EXPECT_EQ(f64_at(48 + 41), -1e-4);
  EXPECT_EQ(b[48 + 49], 1);

  CommandMessage c;
  c.header.n_act = 3;
  c.policy_age_ns = 0x0102030405060708ull;
  c.u[2] = -1.0;
  const Bytes cb = EncodeToBytes(c, EncodeCommand);
  ASSERT_EQ(cb.size(), 32u + 8u + 24u);
  EXPECT_EQ(cb[6], 2);
  EXPECT_EQ(cb[32], 0x08);
  EXPECT_EQ(cb[39], 0x01);
  EXPECT_EQ(cb[40 + 16 + 7], 0xBF);  // -1.0 = 0xBFF0000000000000
  EXPECT_EQ(cb[40 + 16 + 6], 0xF0);
}

// ---- round trips ----

TEST(WireProtocol, StateRoundTripsRandomContents) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 1 + static_cast<int>(rng() % kMaxActuators);
    const StateMessage m = RandomState(rng, n);
    const Bytes b = EncodeToBytes(m, EncodeState);
    ASSERT_EQ(b.size(), kHeaderSize + StatePayloadLength(n));
    StateMessage d;
    ASSERT_EQ(DecodeState(b.data(), b.size(), &d), DecodeResult::kOk);
    EXPECT_EQ(d.header.type, MessageType::kState);
    EXPECT_EQ(d.header.seq, m.header.seq);
    EXPECT_EQ(d.header.n_act, m.header.n_act);
    EXPECT_EQ(d.header.flags, m.header.flags);
    EXPECT_EQ(d.header.t_ns, m.header.t_ns);
    EXPECT_EQ(d.p_c, m.p_c);
    EXPECT_EQ(d.p_r, m.p_r);
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(d.p[i], m.p[i]);
      EXPECT_EQ(d.v[i], m.v[i]);
      EXPECT_EQ(d.v_dot[i], m.v_dot[i]);
      EXPECT_EQ(d.valid[i], m.valid[i]);
    }
  }
}

TEST(WireProtocol, StateCarriesNonFiniteSensorValues) {
  // Non-finite sensor data is a bad-sensor condition for the controller, not
  // a malformed datagram, so it must survive the wire bit for bit.
  StateMessage m;
  m.header.n_act = 1;
  m.p_c = std::numeric_limits<double>::quiet_NaN();
  m.p[0] = std::numeric_limits<double>::infinity();
  const Bytes b = EncodeToBytes(m, EncodeState);
  StateMessage d;
  ASSERT_EQ(DecodeState(b.data(), b.size(), &d), DecodeResult::kOk);
  EXPECT_TRUE(std::isnan(d.p_c));
  EXPECT_TRUE(std::isinf(d.p[0]));
}

TEST(WireProtocol, CommandRoundTripsRandomContents) {
  std::mt19937_64 rng(12);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 1 + static_cast<int>(rng() % kMaxActuators);
    const CommandMessage m = RandomCommand(rng, n);
    const Bytes b = EncodeToBytes(m, EncodeCommand);
    ASSERT_EQ(b.size(), kHeaderSize + CommandPayloadLength(n));
    CommandMessage d;
    ASSERT_EQ(DecodeCommand(b.data(), b.size(), &d), DecodeResult::kOk);
    EXPECT_EQ(d.header.type, MessageType::kCommand);
    EXPECT_EQ(d.header.seq, m.header.seq);
    EXPECT_EQ(d.header.t_ns, m.header.t_ns);
    EXPECT_EQ(d.header.flags, m.header.flags);
    EXPECT_EQ(d.policy_age_ns, m.policy_age_ns);
    for (int i = 0; i < n; ++i) EXPECT_EQ(d.u[i], m.u[i]);
  }
}

TEST(WireProtocol, HelloRoundTripsRandomContents) {
  std::mt19937_64 rng(13);
  for (int trial = 0; trial < 200; ++trial) {
    HelloMessage m;
    m.header = RandomHeader(rng, 1 + static_cast<int>(rng() % kMaxActuators));
    m.rate_hz = RandomDouble(rng);
    const Bytes b = EncodeToBytes(m, EncodeHello);
    ASSERT_EQ(b.size(), kHeaderSize + kHelloPayloadLength);
    HelloMessage d;
    ASSERT_EQ(DecodeHello(b.data(), b.size(), &d), DecodeResult::kOk);
    EXPECT_EQ(d.header.type, MessageType::kHello);
    EXPECT_EQ(d.header.seq, m.header.seq);
    EXPECT_EQ(d.header.n_act, m.header.n_act);
    EXPECT_EQ(d.header.t_ns, m.header.t_ns);
    EXPECT_EQ(d.rate_hz, m.rate_hz);
  }
}

TEST(WireProtocol, FaultRoundTripsRandomContents) {
  std::mt19937_64 rng(14);
  for (int trial = 0; trial < 200; ++trial) {
    std::string reason(rng() % (kMaxReasonLength + 1), ' ');
    for (char& c : reason) c = static_cast<char>('a' + rng() % 26);
    const FaultMessage m = MakeFault(static_cast<std::uint32_t>(rng()),
                                     static_cast<std::uint32_t>(rng()),
                                     static_cast<std::uint16_t>(1 + rng() % 64), rng(), reason);
    const Bytes b = EncodeToBytes(m, EncodeFault);
    ASSERT_EQ(b.size(), kHeaderSize + FaultPayloadLength(reason.size()));
    FaultMessage d;
    ASSERT_EQ(DecodeFault(b.data(), b.size(), &d), DecodeResult::kOk);
    EXPECT_EQ(d.header.type, MessageType::kFault);
    EXPECT_EQ(d.header.seq, m.header.seq);
    EXPECT_EQ(d.header.t_ns, m.header.t_ns);
    EXPECT_EQ(d.code, m.code);
    EXPECT_EQ(d.Reason(), reason);
  }
}

TEST(WireProtocol, SetReasonTruncatesOnUtf8Boundary) {
  FaultMessage f;
  std::string text(199, 'x');
  text += "\xC3\xA9";  // U+00E9, two bytes straddling the 200-byte cap
  f.SetReason(text);
  EXPECT_EQ(f.reason_len, 199);
  f.SetReason(std::string(300, 'y'));
  EXPECT_EQ(f.reason_len, 200);
}

// ---- encoders refuse what decoders reject ----

TEST(WireProtocol, EncodersRefuseInvalidMessages) {
  std::uint8_t buf[kMaxDatagramSize];
  StateMessage s;
  s.header.n_act = 0;
  EXPECT_EQ(EncodeState(s, buf, sizeof buf), 0u);
  s.header.n_act = 65;
  EXPECT_EQ(EncodeState(s, buf, sizeof buf), 0u);
  s.header.n_act = 64;
  EXPECT_EQ(EncodeState(s, buf, sizeof buf), kMaxDatagramSize);
  EXPECT_EQ(EncodeState(s, buf, kMaxDatagramSize - 1), 0u);  // capacity
  s.header.flags = 4;
  EXPECT_EQ(EncodeState(s, buf, sizeof buf), 0u);

  CommandMessage c;
  c.u[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(EncodeCommand(c, buf, sizeof buf), 0u);
  c.u[0] = 0.0;
  c.u[1] = std::numeric_limits<double>::infinity();  // beyond n_act = 1: not sent
  EXPECT_EQ(EncodeCommand(c, buf, sizeof buf), 48u);

  FaultMessage f;
  f.reason_len = 201;
  EXPECT_EQ(EncodeFault(f, buf, sizeof buf), 0u);
}

// ---- every rejection reason ----

TEST(WireProtocol, RejectsTooShort) {
  const Bytes b = Hello();
  for (std::size_t n = 0; n < kHeaderSize; ++n) {
    Header h;
    EXPECT_EQ(DecodeHeader(b.data(), n, &h), DecodeResult::kTooShort) << n;
  }
}

TEST(WireProtocol, RejectsBadMagic) {
  Bytes b = Hello();
  b[3] = '2';  // "PNM2"
  Reseal(b);
  EXPECT_EQ(HeaderResult(b), DecodeResult::kBadMagic);
  b = Hello();
  Put32(b, 0, 0x504E4D31u);  // big-endian spelling of the magic
  Reseal(b);
  EXPECT_EQ(HeaderResult(b), DecodeResult::kBadMagic);
}

TEST(WireProtocol, RejectsBadVersion) {
  for (std::uint16_t v : {std::uint16_t{0}, std::uint16_t{2}, std::uint16_t{0x0100}}) {
    Bytes b = Hello();
    Put16(b, 4, v);
    Reseal(b);
    EXPECT_EQ(HeaderResult(b), DecodeResult::kBadVersion) << v;
  }
}

TEST(WireProtocol, RejectsUnknownType) {
  for (std::uint16_t t : {std::uint16_t{0}, std::uint16_t{5}, std::uint16_t{0xFFFF}}) {
    Bytes b = Hello();
    Put16(b, 6, t);
    Reseal(b);
    EXPECT_EQ(HeaderResult(b), DecodeResult::kBadType) << t;
  }
}

TEST(WireProtocol, TypedDecoderRejectsOtherTypes) {
  const Bytes b = Hello();
  StateMessage s;
  CommandMessage c;
  FaultMessage f;
  EXPECT_EQ(DecodeState(b.data(), b.size(), &s), DecodeResult::kBadType);
  EXPECT_EQ(DecodeCommand(b.data(), b.size(), &c), DecodeResult::kBadType);
  EXPECT_EQ(DecodeFault(b.data(), b.size(), &f), DecodeResult::kBadType);
}

TEST(WireProtocol, ReceiverTypeFilters) {
  EXPECT_TRUE(AcceptedByController(MessageType::kHello));
  EXPECT_TRUE(AcceptedByController(MessageType::kState));
  EXPECT_TRUE(AcceptedByController(MessageType::kFault));
  EXPECT_FALSE(AcceptedByController(MessageType::kCommand));
  EXPECT_TRUE(AcceptedByDriver(MessageType::kHello));
  EXPECT_TRUE(AcceptedByDriver(MessageType::kCommand));
  EXPECT_TRUE(AcceptedByDriver(MessageType::kFault));
  EXPECT_FALSE(AcceptedByDriver(MessageType::kState));
}

TEST(WireProtocol, RejectsDatagramLengthMismatch) {
  std::mt19937_64 rng(3);
  const Bytes good = EncodeToBytes(RandomState(rng, 3), EncodeState);
  StateMessage s;
  Bytes b(good.begin(), good.end() - 1);  // truncated payload
  EXPECT_EQ(DecodeState(b.data(), b.size(), &s), DecodeResult::kBadPayloadLength);
  b = good;
  b.push_back(0);  // trailing byte
  EXPECT_EQ(DecodeState(b.data(), b.size(), &s), DecodeResult::kBadPayloadLength);
  b = good;
  Put32(b, 24, 0xFFFFFFFFu);  // payload_len that would wrap a 32-bit sum
  Reseal(b);
  EXPECT_EQ(DecodeState(b.data(), b.size(), &s), DecodeResult::kBadPayloadLength);
}

TEST(WireProtocol, RejectsPayloadLengthNotTheTypes) {
  std::mt19937_64 rng(4);
  // Datagram and payload_len agree but are not 16 + 25 n_act, 8 + 8 n_act, 8.
  std::vector<Bytes> goods = {EncodeToBytes(RandomState(rng, 3), EncodeState),
                              EncodeToBytes(RandomCommand(rng, 3), EncodeCommand), Hello()};
  for (Bytes b : goods) {
    b.push_back(0);
    Put32(b, 24, static_cast<std::uint32_t>(b.size() - kHeaderSize));
    Reseal(b);
    EXPECT_EQ(HeaderResult(b), DecodeResult::kBadPayloadLength);
  }
  // A STATE whose n_act says 4 but whose payload is sized for 3.
  Bytes b = goods[0];
  Put16(b, 12, 4);
  Reseal(b);
  EXPECT_EQ(HeaderResult(b), DecodeResult::kBadPayloadLength);
  // A FAULT too short to hold code and reason_len.
  Bytes f = EncodeToBytes(MakeFault(1, 0, 1, 0, ""), EncodeFault);
  f.resize(kHeaderSize + 5);
  Put32(f, 24, 5);
  Reseal(f);
  EXPECT_EQ(HeaderResult(f), DecodeResult::kBadPayloadLength);
}

TEST(WireProtocol, RejectsNActOutOfRange) {
  for (std::uint16_t n : {std::uint16_t{0}, std::uint16_t{65}, std::uint16_t{0xFFFF}}) {
    Bytes b = Hello();
    Put16(b, 12, n);
    Reseal(b);
    EXPECT_EQ(HeaderResult(b), DecodeResult::kBadNAct) << n;
  }
}

TEST(WireProtocol, RejectsReservedFlags) {
  for (int bit = 2; bit < 16; ++bit) {
    Bytes b = Hello();
    Put16(b, 14, static_cast<std::uint16_t>(1u << bit));
    Reseal(b);
    EXPECT_EQ(HeaderResult(b), DecodeResult::kReservedFlags) << bit;
  }
  Bytes b = Hello();
  Put16(b, 14, 3);  // both defined bits are fine
  Reseal(b);
  EXPECT_EQ(HeaderResult(b), DecodeResult::kOk);
}

TEST(WireProtocol, RejectsBadCrc) {
  std::mt19937_64 rng(5);
  const Bytes good = EncodeToBytes(RandomState(rng, 2), EncodeState);
  for (std::size_t i = 0; i < good.size(); ++i) {
    if (i < 8 || (i >= 24 && i < 28)) continue;  // magic/version/length fail earlier
    Bytes b = good;
    b[i] ^= 0x10;
    EXPECT_EQ(HeaderResult(b), DecodeResult::kBadCrc) << i;
  }
}

TEST(WireProtocol, RejectsValidByteOtherThanZeroOrOne) {
  std::mt19937_64 rng(6);
  Bytes b = EncodeToBytes(RandomState(rng, 3), EncodeState);
  b[kHeaderSize + 16 + 25 * 2 + 24] = 2;
  Reseal(b);
  StateMessage s;
  EXPECT_EQ(DecodeState(b.data(), b.size(), &s), DecodeResult::kBadValid);
  b[kHeaderSize + 16 + 25 * 2 + 24] = 0xFF;
  Reseal(b);
  EXPECT_EQ(DecodeState(b.data(), b.size(), &s), DecodeResult::kBadValid);
}

TEST(WireProtocol, RejectsNonFiniteCommand) {
  std::mt19937_64 rng(7);
  const Bytes good = EncodeToBytes(RandomCommand(rng, 4), EncodeCommand);
  for (double bad : {std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::signaling_NaN(),
                     std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity()}) {
    Bytes b = good;
    PutF64(b, kHeaderSize + 8 + 8 * 3, bad);
    Reseal(b);
    CommandMessage c;
    EXPECT_EQ(DecodeCommand(b.data(), b.size(), &c), DecodeResult::kNonFiniteCommand);
  }
}

TEST(WireProtocol, RejectsBadReasonLength) {
  // reason_len > 200 with a consistent payload_len.
  Bytes b = EncodeToBytes(MakeFault(1, 0, 1, 0, std::string(200, 'a')), EncodeFault);
  b.push_back('a');
  Put16(b, kHeaderSize + 4, 201);
  Put32(b, 24, static_cast<std::uint32_t>(b.size() - kHeaderSize));
  Reseal(b);
  FaultMessage f;
  EXPECT_EQ(DecodeFault(b.data(), b.size(), &f), DecodeResult::kBadReasonLength);
  // reason_len inconsistent with payload_len (both directions).
  for (std::uint16_t len : {std::uint16_t{4}, std::uint16_t{6}}) {
    Bytes c = EncodeToBytes(MakeFault(1, 0, 1, 0, "hello"), EncodeFault);
    Put16(c, kHeaderSize + 4, len);
    Reseal(c);
    EXPECT_EQ(DecodeFault(c.data(), c.size(), &f), DecodeResult::kBadReasonLength) << len;
  }
}

TEST(WireProtocol, ResultNamesAreDistinct) {
  std::vector<std::string> names;
  for (std::size_t i = 0; i < kDecodeResultCount; ++i)
    names.push_back(DecodeResultName(static_cast<DecodeResult>(i)));
  EXPECT_EQ(names.front(), "ok");
  EXPECT_EQ(names.back(), "unauthenticated");
  for (std::size_t i = 0; i < names.size(); ++i)
    for (std::size_t j = i + 1; j < names.size(); ++j) EXPECT_NE(names[i], names[j]);
  EXPECT_STREQ(DecodeResultName(DecodeResult::kBadCrc), "bad_crc");
}

TEST(WireProtocol, SeqNewerUsesSerialArithmetic) {
  EXPECT_TRUE(SeqNewer(1, 0));
  EXPECT_FALSE(SeqNewer(0, 0));
  EXPECT_FALSE(SeqNewer(0, 1));
  EXPECT_TRUE(SeqNewer(0, 0xFFFFFFFFu));           // wraparound at 2^32
  EXPECT_TRUE(SeqNewer(5, 0xFFFFFFF0u));
  EXPECT_FALSE(SeqNewer(0xFFFFFFFFu, 0));
  EXPECT_TRUE(SeqNewer(0x7FFFFFFFu, 0));           // (int32) 2^31 - 1 > 0
  EXPECT_FALSE(SeqNewer(0x80000000u, 0));          // (int32) -2^31 < 0
}

}  // namespace

// ---- REFERENCE and REFERENCE_ACK (the reference endpoint) ----

ReferenceMessage TwoPointReference() {
  ReferenceMessage m;
  m.header.seq = 7;
  m.header.n_act = 2;
  m.header.t_ns = 5;
  m.mode = kReferenceModePressure;
  m.n_points = 2;
  m.t_start = -1.0;
  m.dt = 0.01;
  m.values[0] = 3e5;
  m.values[1] = 4e5;
  m.values[2] = 3.5e5;
  m.values[3] = 4.5e5;
  return m;
}

Bytes EncodeReferenceBytes(const ReferenceMessage& m, const AuthKey* key = nullptr) {
  Bytes out(kMaxReferenceWireSize);
  out.resize(EncodeReference(m, out.data(), out.size(), key));
  return out;
}

TEST(WireProtocol, ReferenceByteLayoutMatchesSpec) {
  const Bytes b = EncodeReferenceBytes(TwoPointReference());
  // Built with Python struct '<IHHIHHQII' + '<HHdd' + '<4d' and zlib.crc32.
  const Bytes expected = {
      0x50, 0x4E, 0x4D, 0x31, 0x01, 0x00, 0x05, 0x00, 0x07, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00,
      0x05, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
      0x34, 0x00, 0x00, 0x00,                          // payload_len 52 = 20 + 8 * 2 * 2
      0x23, 0x18, 0xF5, 0x81,                          // crc32
      0x01, 0x00, 0x02, 0x00,                          // mode 1, n_points 2
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xF0, 0xBF,  // t_start -1.0
      0x7B, 0x14, 0xAE, 0x47, 0xE1, 0x7A, 0x84, 0x3F,  // dt 0.01
      0x00, 0x00, 0x00, 0x00, 0x80, 0x4F, 0x12, 0x41, 0x00, 0x00, 0x00, 0x00, 0x00, 0x6A, 0x18, 0x41,
      0x00, 0x00, 0x00, 0x00, 0xC0, 0x5C, 0x15, 0x41, 0x00, 0x00, 0x00, 0x00, 0x40, 0x77, 0x1B, 0x41};
  EXPECT_EQ(b, expected);
}

TEST(WireProtocol, ReferenceAckByteLayoutMatchesSpec) {
  ReferenceAckMessage m;
  m.header.seq = 7;
  m.header.n_act = 2;
  m.header.t_ns = 9;
  m.t_plant = 1.5;
  m.t_start = 1.25;
  Bytes b(kMaxWireDatagramSize);
  b.resize(EncodeReferenceAck(m, b.data(), b.size()));
  const Bytes expected = {
      0x50, 0x4E, 0x4D, 0x31, 0x01, 0x00, 0x06, 0x00, 0x07, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00,
      0x09, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x00, 0x00, 0xE7, 0x2D, 0xC9, 0xFC,
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xF8, 0x3F, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xF4, 0x3F};
  EXPECT_EQ(b, expected);
  ReferenceAckMessage d;
  ASSERT_EQ(DecodeReferenceAck(b.data(), b.size(), &d), DecodeResult::kOk);
  EXPECT_EQ(d.header.seq, 7u);
  EXPECT_EQ(d.t_plant, 1.5);
  EXPECT_EQ(d.t_start, 1.25);
}

TEST(WireProtocol, ReferenceRoundTripsAtEverySize) {
  std::mt19937_64 rng(15);
  for (int n_act : {1, 2, 7, 64}) {
    const int max_points = static_cast<int>((kMaxReferencePayload - kReferenceFixedLength) / (8u * n_act));
    for (int n_points : {0, 1, 2, max_points}) {
      ReferenceMessage m;
      m.header = RandomHeader(rng, n_act);
      m.mode = static_cast<std::uint16_t>(rng());  // the codec carries any mode: meaning is the channel's
      m.n_points = static_cast<std::uint16_t>(n_points);
      m.t_start = RandomDouble(rng);
      m.dt = RandomDouble(rng);
      for (int i = 0; i < n_points * n_act; ++i) m.values[i] = RandomDouble(rng);
      const Bytes b = EncodeReferenceBytes(m);
      ASSERT_EQ(b.size(), kHeaderSize + ReferencePayloadLength(n_points, n_act)) << n_act << " " << n_points;
      ReferenceMessage d;
      ASSERT_EQ(DecodeReference(b.data(), b.size(), &d), DecodeResult::kOk);
      EXPECT_EQ(d.header.seq, m.header.seq);
      EXPECT_EQ(d.header.n_act, m.header.n_act);
      EXPECT_EQ(d.header.type, MessageType::kReference);
      EXPECT_EQ(d.mode, m.mode);
      EXPECT_EQ(d.n_points, m.n_points);
      EXPECT_EQ(d.t_start, m.t_start);
      EXPECT_EQ(d.dt, m.dt);
      for (int i = 0; i < n_points * n_act; ++i) ASSERT_EQ(d.values[i], m.values[i]);
    }
  }
}

TEST(WireProtocol, ReferenceOver65000BytesIsNotEncodedAndDecodesAsBadLength) {
  ReferenceMessage m = TwoPointReference();
  m.header.n_act = 64;
  m.n_points = 127;  // 20 + 8 * 127 * 64 = 65044 > 65000
  std::vector<std::uint8_t> out(kMaxReferenceWireSize + 1024);
  EXPECT_EQ(EncodeReference(m, out.data(), out.size()), 0u);
  // Forged by hand: the framing refuses it whatever the CRC says.
  const std::size_t payload = ReferencePayloadLength(127, 64);
  Bytes b(kHeaderSize + payload, 0);
  m.n_points = 1;
  Bytes one = EncodeReferenceBytes(m);
  std::copy(one.begin(), one.begin() + kHeaderSize + 4, b.begin());
  Put32(b, 24, static_cast<std::uint32_t>(payload));
  Put16(b, kHeaderSize + 2, 127);
  Reseal(b);
  Header h;
  EXPECT_EQ(DecodeReferenceHeader(b.data(), b.size(), &h), DecodeResult::kBadPayloadLength);
}

TEST(WireProtocol, ReferencePayloadLengthMustMatchNPoints) {
  Bytes b = EncodeReferenceBytes(TwoPointReference());
  Put16(b, kHeaderSize + 2, 3);  // says 3 points, carries 2
  Reseal(b);
  Header h;
  EXPECT_EQ(DecodeReferenceHeader(b.data(), b.size(), &h), DecodeResult::kBadPayloadLength);
  b = EncodeReferenceBytes(TwoPointReference());
  b.pop_back();  // datagram shorter than 32 + payload_len
  EXPECT_EQ(DecodeReferenceHeader(b.data(), b.size(), &h), DecodeResult::kBadPayloadLength);
  Bytes ack(kMaxWireDatagramSize);
  ack.resize(EncodeReferenceAck(ReferenceAckMessage{}, ack.data(), ack.size()));
  Put32(ack, 24, 15);
  ack.pop_back();
  Reseal(ack);
  EXPECT_EQ(DecodeReferenceHeader(ack.data(), ack.size(), &h), DecodeResult::kBadPayloadLength);
}

TEST(WireProtocol, ReferenceTypesOnlyOnTheReferenceEndpoint) {
  const Bytes b = EncodeReferenceBytes(TwoPointReference());
  Header h;
  EXPECT_EQ(DecodeHeader(b.data(), b.size(), &h), DecodeResult::kBadType);  // the driver link
  ASSERT_EQ(DecodeReferenceHeader(b.data(), b.size(), &h), DecodeResult::kOk);
  EXPECT_EQ(h.type, MessageType::kReference);
  ReferenceAckMessage ack;
  EXPECT_EQ(DecodeReferenceAck(b.data(), b.size(), &ack), DecodeResult::kBadType);
  Bytes seven = b;
  Put16(seven, 6, 7);
  Reseal(seven);
  EXPECT_EQ(DecodeReferenceHeader(seven.data(), seven.size(), &h), DecodeResult::kBadType);
}

TEST(WireProtocol, ReferenceWithKeyCarriesTagAndFlag) {
  std::array<std::uint8_t, 32> secret{};
  secret.fill(0x5A);
  const AuthKey key = MakeAuthKey(secret.data(), secret.size());
  const Bytes b = EncodeReferenceBytes(TwoPointReference(), &key);
  ASSERT_EQ(b.size(), kHeaderSize + ReferencePayloadLength(2, 2) + kAuthTagSize);
  EXPECT_EQ(b[14] & kFlagAuthenticated, kFlagAuthenticated);
  ReferenceMessage d;
  EXPECT_EQ(DecodeReference(b.data(), b.size(), &d, &key), DecodeResult::kOk);
  EXPECT_EQ(d.header.flags, 0);
  EXPECT_EQ(DecodeReference(b.data(), b.size(), &d), DecodeResult::kBadPayloadLength);  // no key: the tag is extra
  const Bytes plain = EncodeReferenceBytes(TwoPointReference());
  EXPECT_EQ(DecodeReference(plain.data(), plain.size(), &d, &key), DecodeResult::kUnauthenticated);
}

}  // namespace pneuma
