// Robustness: seeded random mutations and truncations of valid datagrams.
// Decoders and the session must never crash, every datagram decoded kOk must
// re-encode to the very same bytes, and every reply asked for must encode.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "pneuma/hardware/protocol/protocol_session.h"
#include "pneuma/hardware/protocol/wire_protocol.h"

namespace pneuma {
namespace {

using Bytes = std::vector<std::uint8_t>;

double AnyDouble(std::mt19937_64& rng) {
  return std::uniform_real_distribution<double>(-1e6, 1e6)(rng);
}

// A valid datagram of a random type and size.
Bytes RandomValidDatagram(std::mt19937_64& rng) {
  Bytes out(kMaxDatagramSize);
  Header h;
  h.seq = static_cast<std::uint32_t>(rng());
  h.n_act = static_cast<std::uint16_t>(rng() % 4 == 0 ? 1 + rng() % 64 : 1 + rng() % 4);
  h.flags = static_cast<std::uint16_t>(rng() & 3u);
  h.t_ns = rng();
  std::size_t n = 0;
  switch (rng() % 4) {
    case 0: {
      StateMessage m;
      m.header = h;
      m.p_c = AnyDouble(rng);
      m.p_r = AnyDouble(rng);
      for (int i = 0; i < h.n_act; ++i) {
        m.p[i] = AnyDouble(rng);
        m.v[i] = AnyDouble(rng);
        m.v_dot[i] = AnyDouble(rng);
        m.valid[i] = rng() & 1u;
      }
      n = EncodeState(m, out.data(), out.size());
      break;
    }
    case 1: {
      CommandMessage m;
      m.header = h;
      m.policy_age_ns = rng();
      for (int i = 0; i < h.n_act; ++i) m.u[i] = AnyDouble(rng);
      n = EncodeCommand(m, out.data(), out.size());
      break;
    }
    case 2: {
      HelloMessage m;
      m.header = h;
      m.rate_hz = AnyDouble(rng);
      n = EncodeHello(m, out.data(), out.size());
      break;
    }
    default: {
      FaultMessage m;
      m.header = h;
      m.code = static_cast<std::uint32_t>(rng() % 6);
      m.reason_len = static_cast<std::uint16_t>(rng() % (kMaxReasonLength + 1));
      for (int i = 0; i < m.reason_len; ++i) m.reason[i] = static_cast<char>(rng());
      n = EncodeFault(m, out.data(), out.size());
      break;
    }
  }
  out.resize(n);
  return out;
}

void Mutate(std::mt19937_64& rng, Bytes& b) {
  switch (rng() % 6) {
    case 0:  // flip a few bits
      for (int k = 1 + static_cast<int>(rng() % 4); k > 0 && !b.empty(); --k)
        b[rng() % b.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
      break;
    case 1:  // overwrite a few bytes
      for (int k = 1 + static_cast<int>(rng() % 4); k > 0 && !b.empty(); --k)
        b[rng() % b.size()] = static_cast<std::uint8_t>(rng());
      break;
    case 2:  // truncate
      b.resize(rng() % (b.size() + 1));
      break;
    case 3:  // append junk
      for (int k = 1 + static_cast<int>(rng() % 16); k > 0; --k)
        b.push_back(static_cast<std::uint8_t>(rng()));
      break;
    case 4: {  // a special double somewhere in the payload
      if (b.size() < kHeaderSize + 8) break;
      const double specials[] = {std::numeric_limits<double>::quiet_NaN(),
                                 std::numeric_limits<double>::infinity(),
                                 -std::numeric_limits<double>::infinity(), 0.0, -0.0};
      const double x = specials[rng() % 5];
      std::memcpy(b.data() + kHeaderSize + rng() % (b.size() - kHeaderSize - 7), &x, 8);
      break;
    }
    default:  // a small integer in a header field
      if (b.size() >= kHeaderSize) b[rng() % kHeaderSize] = static_cast<std::uint8_t>(rng() % 4);
      break;
  }
}

template <class Msg, class Enc>
void ExpectReencodesIdentically(const Msg& m, Enc encode, const Bytes& b) {
  std::array<std::uint8_t, kMaxDatagramSize> out;
  const std::size_t n = encode(m, out.data(), out.size(), nullptr);
  ASSERT_EQ(n, b.size());
  ASSERT_TRUE(std::equal(b.begin(), b.end(), out.begin()));
}

TEST(WireFuzz, RandomMutationsNeverCrashAndOkDecodesReencode) {
  std::mt19937_64 rng(20240601);
  std::uint8_t secret[32] = {1};
  const AuthKey key = MakeAuthKey(secret, sizeof secret);
  SessionSettings settings;
  settings.n_act = 2;
  ProtocolSession session(settings);
  const PeerAddress peer{kLoopbackIp, 9};
  std::array<std::uint64_t, kDecodeResultCount> seen{};
  StateMessage s;
  CommandMessage c;
  HelloMessage h;
  FaultMessage f;
  constexpr int kIterations = 300000;
  for (int it = 0; it < kIterations; ++it) {
    Bytes b = RandomValidDatagram(rng);
    for (int k = 1 + static_cast<int>(rng() % 2); k > 0; --k) Mutate(rng, b);
    // Half the time reseal, so mutations get past the CRC to deeper checks.
    if (b.size() >= kHeaderSize && (rng() & 1u)) WriteDatagramCrc(b.data(), b.size());

    Header header;
    const DecodeResult r = DecodeHeader(b.data(), b.size(), &header);
    ++seen[static_cast<std::size_t>(r)];
    const DecodeResult rs = DecodeState(b.data(), b.size(), &s);
    const DecodeResult rc = DecodeCommand(b.data(), b.size(), &c);
    const DecodeResult rh = DecodeHello(b.data(), b.size(), &h);
    const DecodeResult rf = DecodeFault(b.data(), b.size(), &f);
    for (DecodeResult x : {rs, rc, rh, rf}) ++seen[static_cast<std::size_t>(x)];
    // The same bytes on a keyed link: untagged, so never past authentication.
    const DecodeResult keyed = DecodeHeader(b.data(), b.size(), &header, &key);
    ++seen[static_cast<std::size_t>(keyed)];
    ASSERT_NE(keyed, DecodeResult::kOk);
    // At most one typed decoder accepts a datagram, and only if the header did.
    const int oks = (rs == DecodeResult::kOk) + (rc == DecodeResult::kOk) +
                    (rh == DecodeResult::kOk) + (rf == DecodeResult::kOk);
    ASSERT_LE(oks, 1);
    if (oks == 1) {
      ASSERT_EQ(r, DecodeResult::kOk);
    }
    if (rs == DecodeResult::kOk) ExpectReencodesIdentically(s, EncodeState, b);
    if (rc == DecodeResult::kOk) ExpectReencodesIdentically(c, EncodeCommand, b);
    if (rh == DecodeResult::kOk) ExpectReencodesIdentically(h, EncodeHello, b);
    if (rf == DecodeResult::kOk) ExpectReencodesIdentically(f, EncodeFault, b);
    if (HasFatalFailure()) return;

    // The session takes the same bytes; whatever it asks to send must encode.
    const SessionAction a = session.Handle(b.data(), b.size(), peer, it * 1000000LL);
    std::array<std::uint8_t, kMaxDatagramSize> out;
    if (a.reply == SessionReply::kHello) {
      ASSERT_GT(EncodeHello(a.hello, out.data(), out.size()), 0u);
    }
    if (a.reply == SessionReply::kCommand) {
      CommandMessage cmd;
      cmd.header = a.command_header;
      ASSERT_GT(EncodeCommand(cmd, out.data(), out.size()), 0u);
    }
    if (a.send_fault) {
      ASSERT_GT(EncodeFault(a.fault, out.data(), out.size()), 0u);
    }
  }
  // The mutations reached every rejection reason, so the test exercises
  // every branch of the decoder.
  for (std::size_t i = 0; i < kDecodeResultCount; ++i)
    EXPECT_GT(seen[i], 0u) << DecodeResultName(static_cast<DecodeResult>(i));
  EXPECT_GT(session.counters().states_newer, 0u);
}

}  // namespace
}  // namespace pneuma
