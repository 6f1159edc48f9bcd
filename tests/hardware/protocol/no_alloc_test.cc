// The reply path never allocates: encode, decode, the session and the UDP
// calls run with a counting global operator new armed.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <new>
#include <vector>

#include "pneuma/hardware/protocol/protocol_session.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/hardware/protocol/watchdog.h"
#include "pneuma/hardware/protocol/wire_protocol.h"

namespace {
bool g_counting = false;
long g_allocations = 0;
}  // namespace

// Replacing the global allocator affects this whole test binary; it only
// counts (while armed) and otherwise behaves like the default.
void* operator new(std::size_t size) {
  if (g_counting) ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace pneuma {
namespace {

std::vector<std::uint8_t> Encoded(const HelloMessage& m) {
  std::vector<std::uint8_t> b(kMaxDatagramSize);
  b.resize(EncodeHello(m, b.data(), b.size()));
  return b;
}

TEST(NoAlloc, ReplyPathDoesNotAllocate) {
  SessionSettings settings;
  settings.n_act = 64;
  ProtocolSession session(settings);
  DriverWatchdog watchdog;
  UdpSocket controller(PeerAddress{kLoopbackIp, 0});
  UdpSocket driver(PeerAddress{kLoopbackIp, 0});
  HelloMessage hello;
  hello.header.n_act = 64;
  const std::vector<std::uint8_t> hello_bytes = Encoded(hello);
  StateMessage state;
  state.header.n_act = 64;
  state.p_c = 6e5;
  state.p_r = 1e5;
  for (int i = 0; i < 64; ++i) {
    state.p[i] = 2e5;
    state.v[i] = 1e-5;
    state.valid[i] = true;
  }
  std::uint8_t in[kMaxDatagramSize];
  std::uint8_t out[kMaxDatagramSize];
  long replies = 0;

  g_allocations = 0;
  g_counting = true;
  SessionAction a = session.Handle(hello_bytes.data(), hello_bytes.size(), driver.local_address(), 0);
  for (std::uint32_t seq = 0; seq < 200; ++seq) {
    state.header.seq = seq / 2;           // every state twice: duplicates too
    state.valid[seq % 64] = seq % 3 != 0;  // bad-sensor episodes and their FAULTs
    const std::size_t n = EncodeState(state, in, sizeof in);
    driver.SendTo(in, n, controller.local_address());
    const UdpRecvResult r = controller.RecvFrom(in, sizeof in, 100000);
    if (r.status != UdpStatus::kOk) break;
    a = session.Handle(in, r.size, r.from, seq);
    if (a.reply == SessionReply::kCommand) {
      CommandMessage cmd;
      cmd.header = a.command_header;
      const std::size_t m = EncodeCommand(cmd, out, sizeof out);
      controller.SendTo(out, m, a.to);
      ++replies;
    }
    if (a.send_fault) controller.SendTo(out, EncodeFault(a.fault, out, sizeof out), a.to);
    in[0] ^= 0xFF;  // and a malformed one
    session.Handle(in, r.size, r.from, seq);
    while (driver.RecvFrom(out, sizeof out, 0).status == UdpStatus::kOk) watchdog.OnValidCommand();
    watchdog.OnTick();
  }
  g_counting = false;
  EXPECT_EQ(g_allocations, 0);
  EXPECT_EQ(replies, 200);
  EXPECT_GT(session.counters().bad_sensor_episodes, 0u);
}

// Nothing is sized from a packet field beyond the protocol's caps: sealed
// datagrams whose n_act, payload_len and reason_len claim the maximum of
// their field types are rejected without allocating, from the run's peer
// and from strangers, and so are FAULTs, which are never answered.
TEST(NoAlloc, HostileFieldsAreRejectedWithoutAllocating) {
  ProtocolSession session(SessionSettings{});
  const PeerAddress peer{kLoopbackIp, 40000}, stranger{kLoopbackIp, 40001};
  HelloMessage hello;
  const std::vector<std::uint8_t> hello_bytes = Encoded(hello);
  session.Handle(hello_bytes.data(), hello_bytes.size(), peer, 0);
  std::uint8_t d[kMaxDatagramSize + 64] = {};
  auto put16 = [&](int at, std::uint16_t v) { d[at] = v & 0xFF; d[at + 1] = v >> 8; };
  auto put32 = [&](int at, std::uint32_t v) { for (int i = 0; i < 4; ++i) d[at + i] = (v >> (8 * i)) & 0xFF; };
  g_allocations = 0;
  g_counting = true;
  std::uint64_t answered = 0;
  for (int type = 1; type <= 4; ++type) {
    for (int field = 0; field < 3; ++field) {
      std::memset(d, 0, sizeof d);
      put32(0, kWireMagic);
      put16(4, kWireVersion);
      put16(6, static_cast<std::uint16_t>(type));
      put16(12, field == 0 ? 0xFFFF : 1);                 // n_act
      put32(24, field == 1 ? 0xFFFFFFFFu : 6 + 0xFFFF);   // payload_len
      put16(kHeaderSize + 4, 0xFFFF);                      // a FAULT's reason_len
      for (std::size_t size : {kHeaderSize + 6, sizeof d}) {
        WriteDatagramCrc(d, size);
        for (PeerAddress from : {peer, stranger}) {
          const SessionAction a = session.Handle(d, size, from, type * 10 + field);
          answered += a.reply != SessionReply::kNone;
          EXPECT_EQ(a.drop, DropReason::kMalformed);
        }
      }
    }
  }
  g_counting = false;
  EXPECT_EQ(g_allocations, 0);
  EXPECT_EQ(answered, 0u);
  EXPECT_EQ(session.counters().Dropped(), 48u);
}

}  // namespace
}  // namespace pneuma
