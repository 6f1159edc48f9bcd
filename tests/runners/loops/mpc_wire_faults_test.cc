// The controller loop against a scripted driver on loopback: NaN sensors get
// the safe value and one FAULT 1 per episode, duplicate and out-of-order
// STATEs are still answered, and the controller keeps answering throughout.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <thread>

#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/hardware/protocol/wire_protocol.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/loops/udp_loop.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

struct Bound {
  std::atomic<int> port{0};
};

TEST(MpcWire, NanSensorsDuplicatesAndReordering) {
  MpcController mpc(ShippedProblemConfig("chamber-sine"), MakeSolver("boxddp"), MpcSettings{});
  Bound bound;
  std::atomic<bool> stop{false};
  UdpLoopOptions lo;
  lo.synchronous_planning = true;
  lo.stop = &stop;
  lo.on_bound = [](int port, void* b) { static_cast<Bound*>(b)->port = port; };
  lo.on_bound_ctx = &bound;
  UdpLoopSummary summary;
  std::thread loop([&] { summary = RunUdpController(mpc, lo); });
  while (bound.port == 0) std::this_thread::yield();
  UdpSocket driver(PeerAddress{kLoopbackIp, 0});
  const PeerAddress controller{kLoopbackIp, static_cast<uint16_t>(bound.port.load())};
  uint8_t buf[kMaxDatagramSize];

  auto receive = [&](MessageType want, auto* out) {
    for (int tries = 0; tries < 50; ++tries) {
      const UdpRecvResult r = driver.RecvFrom(buf, sizeof buf, 200000);
      if (r.status != UdpStatus::kOk) continue;
      Header h;
      if (DecodeHeader(buf, r.size, &h) != DecodeResult::kOk || h.type != want) continue;
      if constexpr (std::is_same_v<std::decay_t<decltype(*out)>, CommandMessage>) {
        return DecodeCommand(buf, r.size, out) == DecodeResult::kOk;
      } else if constexpr (std::is_same_v<std::decay_t<decltype(*out)>, FaultMessage>) {
        return DecodeFault(buf, r.size, out) == DecodeResult::kOk;
      } else {
        return DecodeHello(buf, r.size, out) == DecodeResult::kOk;
      }
    }
    return false;
  };
  HelloMessage hello;
  hello.header.type = MessageType::kHello;
  hello.header.n_act = 1;
  hello.rate_hz = 200;
  driver.SendTo(buf, EncodeHello(hello, buf, sizeof buf), controller);
  HelloMessage reply;
  ASSERT_TRUE(receive(MessageType::kHello, &reply));

  auto send_state = [&](uint32_t seq, double p) {
    StateMessage s;
    s.header.type = MessageType::kState;
    s.header.seq = seq;
    s.header.n_act = 1;
    s.header.t_ns = static_cast<uint64_t>(seq) * 5000000ull;
    s.p_c = 620e3;
    s.p_r = 101325;
    s.p[0] = p;
    s.v[0] = 5e-6;
    s.v_dot[0] = 0;
    s.valid[0] = true;
    driver.SendTo(buf, EncodeState(s, buf, sizeof buf), controller);
  };
  CommandMessage cmd;
  for (uint32_t seq = 0; seq < 20; ++seq) {
    send_state(seq, 101325 + 1000.0 * seq);
    ASSERT_TRUE(receive(MessageType::kCommand, &cmd)) << seq;
    EXPECT_EQ(cmd.header.seq, seq);
    EXPECT_TRUE(std::isfinite(cmd.u[0]));
  }
  // NaN pressure: the safe value, flagged, and one FAULT code 1 for the episode.
  send_state(20, std::nan(""));
  ASSERT_TRUE(receive(MessageType::kCommand, &cmd));
  EXPECT_EQ(cmd.u[0], -1.0);
  EXPECT_TRUE(cmd.header.flags & kCommandFlagSafeValue);
  FaultMessage fault;
  ASSERT_TRUE(receive(MessageType::kFault, &fault));
  EXPECT_EQ(fault.code, kFaultBadSensor);
  send_state(21, std::nan(""));
  ASSERT_TRUE(receive(MessageType::kCommand, &cmd));
  EXPECT_EQ(cmd.u[0], -1.0);
  // Good data again: planned commands resume.
  send_state(22, 150e3);
  ASSERT_TRUE(receive(MessageType::kCommand, &cmd));
  EXPECT_NE(cmd.u[0], -1.0);
  // A duplicate and an older STATE are answered (for the newest state).
  send_state(22, 150e3);
  ASSERT_TRUE(receive(MessageType::kCommand, &cmd));
  EXPECT_EQ(cmd.header.seq, 22u);
  send_state(10, 150e3);
  ASSERT_TRUE(receive(MessageType::kCommand, &cmd));
  EXPECT_EQ(cmd.header.seq, 10u);
  stop = true;
  loop.join();
  // Shutdown: the all-safe COMMAND for the newest STATE, then FAULT 6.
  ASSERT_TRUE(receive(MessageType::kCommand, &cmd));
  EXPECT_EQ(cmd.header.seq, 22u);
  EXPECT_EQ(cmd.u[0], -1.0);
  EXPECT_TRUE(cmd.header.flags & kCommandFlagSafeValue);
  ASSERT_TRUE(receive(MessageType::kFault, &fault));
  EXPECT_EQ(fault.code, kFaultShutdown);
  EXPECT_EQ(summary.states_answered, 25u);
  EXPECT_EQ(summary.faults_sent_by_code[1], 1u);  // one FAULT 1 for the one bad-sensor episode
  EXPECT_EQ(summary.faults_sent_by_code[6], 1u);
  EXPECT_EQ(summary.faults_sent, 2u);
  // (No latency assertion: with synchronous planning the reply waits for the plan.)
}

}  // namespace
}  // namespace pneuma
