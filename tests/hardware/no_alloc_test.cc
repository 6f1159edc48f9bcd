// The reply path never allocates: encode, decode, the session and the UDP
// calls run with a counting global operator new armed.
#include <gtest/gtest.h>

#include <cstdlib>
#include <new>
#include <vector>

#include "hardware/protocol_session.h"
#include "hardware/udp.h"
#include "hardware/watchdog.h"
#include "hardware/wire_protocol.h"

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

}  // namespace
}  // namespace pneuma
