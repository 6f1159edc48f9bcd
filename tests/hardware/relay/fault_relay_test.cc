// The fault-injecting relay (`pneuma relay`) between a scripted driver and a
// scripted controller on loopback: it forwards both ways, injects what it is
// asked to and counts it, rewrites sensors with a valid CRC, gives each
// driver address its own upstream port, and checks the controller's replies.
#include "pneuma/hardware/relay/fault_relay.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <set>
#include <thread>

#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/hardware/protocol/wire_protocol.h"

namespace pneuma {
namespace {

constexpr int kNAct = 2;

class RelayTest : public ::testing::Test {
 protected:
  void Start(RelayOptions o) {
    o.to = FormatUdpUrl(controller_.local_address());
    o.quiet = true;
    o.install_signal_handlers = false;
    o.stop = &stop_;
    o.on_bound = [](int port, void* p) { static_cast<std::atomic<int>*>(p)->store(port); };
    o.on_bound_ctx = &port_;
    options_ = o;
    thread_ = std::thread([this] { code_ = RunRelay(options_, &summary_); });
    while (port_.load() == 0) std::this_thread::yield();
    relay_ = PeerAddress{kLoopbackIp, static_cast<std::uint16_t>(port_.load())};
  }
  const RelaySummary& Stop() {
    stop_ = true;
    thread_.join();
    EXPECT_EQ(code_, kRelayExitOk);
    return summary_;
  }
  void TearDown() override {
    if (thread_.joinable()) Stop();
  }
  static StateMessage State(std::uint32_t seq) {
    StateMessage s;
    s.header.seq = seq;
    s.header.n_act = kNAct;
    s.p_c = 6e5;
    s.p_r = 1e5;
    for (int i = 0; i < kNAct; ++i) {
      s.p[i] = 2e5;
      s.v[i] = 1e-5;
      s.valid[i] = true;
    }
    return s;
  }
  void SendState(UdpSocket& from, std::uint32_t seq) {
    const std::size_t n = EncodeState(State(seq), buf_, sizeof buf_);
    from.SendTo(buf_, n, relay_);
  }
  // Receives on the controller side: what arrived, from where.
  bool ReceiveAtController(UdpRecvResult* r, std::int64_t timeout_us = 200000) {
    *r = controller_.RecvFrom(buf_, sizeof buf_, timeout_us);
    return r->status == UdpStatus::kOk;
  }
  void ReplyCommand(std::uint32_t seq, PeerAddress to, double u, std::uint16_t flags = 0) {
    CommandMessage c;
    c.header.seq = seq;
    c.header.n_act = kNAct;
    c.header.flags = flags;
    for (int i = 0; i < kNAct; ++i) c.u[i] = u;
    std::uint8_t out[kMaxDatagramSize];
    controller_.SendTo(out, EncodeCommand(c, out, sizeof out), to);
  }

  UdpSocket controller_{PeerAddress{kLoopbackIp, 0}};
  UdpSocket driver_{PeerAddress{kLoopbackIp, 0}};
  std::atomic<bool> stop_{false};
  std::atomic<int> port_{0};
  RelayOptions options_;
  RelaySummary summary_;
  int code_ = -1;
  std::thread thread_;
  PeerAddress relay_{};
  std::uint8_t buf_[kMaxDatagramSize + 64];
};

TEST_F(RelayTest, ForwardsBothWaysAndChecksTheReplies) {
  Start(RelayOptions{});
  for (std::uint32_t seq = 0; seq < 20; ++seq) {
    SendState(driver_, seq);
    UdpRecvResult r;
    ASSERT_TRUE(ReceiveAtController(&r)) << seq;
    StateMessage st;
    ASSERT_EQ(DecodeState(buf_, r.size, &st), DecodeResult::kOk);
    EXPECT_EQ(st.header.seq, seq);
    // Answer all but the last; the 10th out of bounds.
    if (seq < 19) ReplyCommand(seq, r.from, seq == 10 ? 3.0 : 0.5);
    const UdpRecvResult d = driver_.RecvFrom(buf_, sizeof buf_, 200000);
    if (seq < 19) {
      ASSERT_EQ(d.status, UdpStatus::kOk);
      EXPECT_EQ(d.from, relay_);  // the driver hears the relay, as it would the controller
    }
  }
  const RelaySummary& s = Stop();
  EXPECT_EQ(s.up.received, 20u);
  EXPECT_EQ(s.up.sent, 20u);
  EXPECT_EQ(s.down.sent, 19u);
  EXPECT_EQ(s.up.lost + s.up.duplicated + s.up.reordered + s.up.flipped, 0u);
  EXPECT_EQ(s.states_tracked, 20u);
  EXPECT_EQ(s.states_answered, 19u);
  EXPECT_EQ(s.states_pending + s.states_unanswered, 1u);
  EXPECT_EQ(s.commands_checked, 19u);
  EXPECT_EQ(s.commands_out_of_bounds, 1u);
  EXPECT_EQ(s.u_seen_max, 3.0);
  EXPECT_EQ(s.driver_sources, 1u);
}

TEST_F(RelayTest, LossAndCorruptionAreInjectedAndCounted) {
  RelayOptions o;
  o.faults.corrupt = 1.0;  // every datagram, the three kinds in turn
  Start(o);
  std::set<DecodeResult> seen;
  for (std::uint32_t seq = 0; seq < 30; ++seq) {
    SendState(driver_, seq);
    UdpRecvResult r;
    ASSERT_TRUE(ReceiveAtController(&r));
    StateMessage st;
    const DecodeResult d = DecodeState(buf_, r.size, &st);
    EXPECT_NE(d, DecodeResult::kOk) << seq;
    seen.insert(d);
  }
  const RelaySummary& s = Stop();
  EXPECT_EQ(s.up.flipped, 10u);
  EXPECT_EQ(s.up.bad_magic, 10u);
  EXPECT_EQ(s.up.truncated, 10u);
  EXPECT_EQ(s.states_tracked, 0u);  // nothing the controller could answer
  EXPECT_TRUE(seen.count(DecodeResult::kBadMagic));
  EXPECT_TRUE(seen.count(DecodeResult::kBadCrc));
  EXPECT_TRUE(seen.count(DecodeResult::kTooShort) || seen.count(DecodeResult::kBadPayloadLength));
}

TEST_F(RelayTest, TotalLossDropsEverythingAndCountsIt) {
  RelayOptions o;
  o.faults.loss = 1.0;
  Start(o);
  for (std::uint32_t seq = 0; seq < 10; ++seq) SendState(driver_, seq);
  UdpRecvResult r;
  EXPECT_FALSE(ReceiveAtController(&r, 100000));
  const RelaySummary& s = Stop();
  EXPECT_EQ(s.up.received, 10u);
  EXPECT_EQ(s.up.lost, 10u);
  EXPECT_EQ(s.up.sent, 0u);
}

TEST_F(RelayTest, SensorBurstsRewriteWithAValidCrcAndTheSafeReplyIsChecked) {
  RelayOptions o;
  o.faults.sensor_every_s = 0.001;  // the first burst begins within 1 ms and lasts 10 s
  o.faults.sensor_length_s = 10.0;
  Start(o);
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  for (std::uint32_t seq = 0; seq < 10; ++seq) {
    SendState(driver_, seq);
    UdpRecvResult r;
    ASSERT_TRUE(ReceiveAtController(&r));
    StateMessage st;
    ASSERT_EQ(DecodeState(buf_, r.size, &st), DecodeResult::kOk) << "resealed: the CRC is valid";
    // Burst 0 is NaN pressure on one actuator.
    const int bad = std::isnan(st.p[0]) ? 0 : 1;
    EXPECT_TRUE(std::isnan(st.p[bad]));
    EXPECT_FALSE(std::isnan(st.p[1 - bad]));
    // A controller that vents only half the time.
    ReplyCommand(seq, r.from, seq % 2 ? -1.0 : 0.5, kCommandFlagSafeValue);
    driver_.RecvFrom(buf_, sizeof buf_, 200000);
  }
  const RelaySummary& s = Stop();
  EXPECT_EQ(s.sensor[static_cast<int>(SensorFault::kNanPressure)], 10u);
  EXPECT_EQ(s.sensor_bursts, 1u);
  EXPECT_EQ(s.sensor_replies_checked, 10u);
  EXPECT_EQ(s.sensor_replies_safe, 5u);
}

TEST_F(RelayTest, ForeignCopiesComeFromAnotherAddressAndARestartGetsANewUpstream) {
  RelayOptions o;
  o.faults.foreign = 1.0;
  Start(o);
  SendState(driver_, 1);
  std::set<std::uint16_t> ports;
  for (int i = 0; i < 2; ++i) {
    UdpRecvResult r;
    ASSERT_TRUE(ReceiveAtController(&r));
    ports.insert(r.from.port);
  }
  EXPECT_EQ(ports.size(), 2u) << "the copy comes from a foreign address";
  // A second driver (a restarted rig on a new port) gets its own upstream.
  UdpSocket driver2(PeerAddress{kLoopbackIp, 0});
  SendState(driver2, 1);
  for (int i = 0; i < 2; ++i) {
    UdpRecvResult r;
    ASSERT_TRUE(ReceiveAtController(&r));
    ports.insert(r.from.port);
  }
  EXPECT_EQ(ports.size(), 3u);
  const RelaySummary& s = Stop();
  EXPECT_EQ(s.foreign_sent, 2u);
  EXPECT_EQ(s.driver_sources, 2u);
  EXPECT_EQ(s.states_tracked, 2u);
}

TEST_F(RelayTest, DuplicatesAreInjected) {
  RelayOptions o;
  o.faults.duplicate = 1.0;
  Start(o);
  SendState(driver_, 7);
  int copies = 0;
  UdpRecvResult r;
  while (ReceiveAtController(&r, 100000)) ++copies;
  EXPECT_EQ(copies, 2);
  const RelaySummary& s = Stop();
  EXPECT_EQ(s.up.duplicated, 1u);
  EXPECT_EQ(s.states_tracked, 1u);  // the copy is the same STATE
}

TEST_F(RelayTest, ReorderingSwapsADatagramWithItsSuccessor) {
  RelayOptions o;
  o.faults.reorder = 1.0;
  Start(o);
  SendState(driver_, 1);
  SendState(driver_, 2);  // 1 is held; 2 passes (one held at a time), then 1
  std::uint32_t order[2] = {0, 0};
  for (auto& seq : order) {
    UdpRecvResult r;
    ASSERT_TRUE(ReceiveAtController(&r));
    StateMessage st;
    ASSERT_EQ(DecodeState(buf_, r.size, &st), DecodeResult::kOk);
    seq = st.header.seq;
  }
  EXPECT_EQ(order[0], 2u);
  EXPECT_EQ(order[1], 1u);
  EXPECT_EQ(Stop().up.reordered, 1u);
}

TEST(RelayOptionsCheck, BadProbabilitiesAreRejected) {
  RelayOptions o;
  o.to = "udp://127.0.0.1:9";
  o.quiet = true;
  o.install_signal_handlers = false;
  o.faults.loss = 0.7;
  o.faults.corrupt = 0.7;  // loss + corrupt > 1
  EXPECT_EQ(RunRelay(o), kRelayExitBadInput);
  o.faults.corrupt = 0.1;
  o.to = "udp://127.0.0.1:0";
  EXPECT_EQ(RunRelay(o), kRelayExitBadInput);
}

}  // namespace
}  // namespace pneuma
