// Controller-side protocol rules (spec: opening a run, time base, sequence
// numbers, validity), driven through raw datagrams as a socket would.
#include "pneuma/hardware/protocol/protocol_session.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <string>
#include <limits>
#include <stdexcept>
#include <vector>

namespace pneuma {
namespace {

using Bytes = std::vector<std::uint8_t>;

constexpr int kNAct = 3;
constexpr PeerAddress kDriver{kLoopbackIp, 40000};
constexpr PeerAddress kStranger{kLoopbackIp, 40001};
constexpr std::int64_t kSecond = 1000000000;

Bytes HelloBytes(std::uint32_t seq, std::uint64_t t_ns, int n_act = kNAct) {
  HelloMessage m;
  m.header.seq = seq;
  m.header.n_act = static_cast<std::uint16_t>(n_act);
  m.header.t_ns = t_ns;
  m.rate_hz = 250.0;
  Bytes b(kMaxDatagramSize);
  b.resize(EncodeHello(m, b.data(), b.size()));
  return b;
}

StateMessage GoodState(std::uint32_t seq, std::uint64_t t_ns, int n_act = kNAct) {
  StateMessage m;
  m.header.seq = seq;
  m.header.n_act = static_cast<std::uint16_t>(n_act);
  m.header.t_ns = t_ns;
  m.p_c = 6e5;
  m.p_r = 1e5;
  for (int i = 0; i < n_act; ++i) {
    m.p[i] = 2e5 + i;
    m.v[i] = 1e-5;
    m.v_dot[i] = 0.0;
    m.valid[i] = true;
  }
  return m;
}

Bytes Encode(const StateMessage& m) {
  Bytes b(kMaxDatagramSize);
  b.resize(EncodeState(m, b.data(), b.size()));
  return b;
}

Bytes StateBytes(std::uint32_t seq, std::uint64_t t_ns) { return Encode(GoodState(seq, t_ns)); }

class SessionTest : public ::testing::Test {
 protected:
  SessionTest() : session_(Settings()) {}
  static SessionSettings Settings() {
    SessionSettings s;
    s.n_act = kNAct;
    s.rate_hz = 100.0;
    return s;
  }
  SessionAction Send(const Bytes& b, PeerAddress from = kDriver) {
    now_ns_ += 1000;  // controller clock moves a microsecond per datagram
    return session_.Handle(b.data(), b.size(), from, now_ns_);
  }
  ProtocolSession session_;
  std::int64_t now_ns_ = 0;
};

TEST(ProtocolSessionSettings, RejectsInvalidSettings) {
  SessionSettings s;
  s.n_act = 0;
  EXPECT_THROW(ProtocolSession{s}, std::invalid_argument);
  s.n_act = 65;
  EXPECT_THROW(ProtocolSession{s}, std::invalid_argument);
  s.n_act = 64;
  s.rate_hz = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ProtocolSession{s}, std::invalid_argument);
  s.rate_hz = 100.0;
  EXPECT_NO_THROW(ProtocolSession{s});
}

TEST_F(SessionTest, HelloIsAnsweredWithSameSeqOwnRateAndNAct) {
  const SessionAction a = Send(HelloBytes(77, 5000));
  EXPECT_EQ(a.reply, SessionReply::kHello);
  EXPECT_TRUE(a.new_run);
  EXPECT_FALSE(a.send_fault);
  EXPECT_EQ(a.to, kDriver);
  EXPECT_EQ(a.hello.header.seq, 77u);
  EXPECT_EQ(a.hello.header.n_act, kNAct);
  EXPECT_EQ(a.hello.rate_hz, 100.0);
  EXPECT_TRUE(session_.in_run());
  EXPECT_EQ(session_.peer(), kDriver);
  EXPECT_EQ(session_.peer_rate_hz(), 250.0);
  EXPECT_EQ(session_.hello_t_ns(), 5000u);
  // The reply encodes to a valid HELLO.
  std::uint8_t buf[kMaxDatagramSize];
  EXPECT_GT(EncodeHello(a.hello, buf, sizeof buf), 0u);
}

TEST_F(SessionTest, HelloWithWrongNActIsAnsweredByFault4AndKeepsTheRun) {
  Send(HelloBytes(1, 0));
  Send(StateBytes(10, 1000));
  const SessionAction a = Send(HelloBytes(9, 0, kNAct + 1), kStranger);
  EXPECT_EQ(a.reply, SessionReply::kNone);
  ASSERT_TRUE(a.send_fault);
  EXPECT_EQ(a.to, kStranger);
  EXPECT_EQ(a.fault.code, kFaultProtocolError);
  EXPECT_EQ(a.fault.header.seq, 9u);
  EXPECT_NE(a.fault.Reason().find("expects 3"), std::string_view::npos) << a.fault.Reason();
  EXPECT_EQ(session_.counters().hellos_rejected, 1u);
  // Rate-limited on its own limiter: a second rejection within a second is
  // held back (counted), the next one after a second is sent.
  EXPECT_FALSE(Send(HelloBytes(10, 0, 1), kStranger).send_fault);
  EXPECT_EQ(session_.counters().hello_faults_suppressed, 1u);
  now_ns_ += kSecond;
  EXPECT_TRUE(Send(HelloBytes(11, 0, 1), kStranger).send_fault);
  EXPECT_EQ(session_.counters().hellos_rejected, 3u);
  // The running run is untouched.
  EXPECT_EQ(session_.peer(), kDriver);
  EXPECT_EQ(Send(StateBytes(11, 2000)).reply, SessionReply::kCommand);
}

TEST_F(SessionTest, StateBeforeHelloIsDroppedAndCounted) {
  const SessionAction a = Send(StateBytes(1, 0));
  EXPECT_EQ(a.reply, SessionReply::kNone);
  EXPECT_EQ(a.drop, DropReason::kNoRun);
  EXPECT_EQ(session_.counters().no_run, 1u);
  EXPECT_FALSE(session_.has_state());
}

TEST_F(SessionTest, StateFromAnotherPeerIsDropped) {
  Send(HelloBytes(1, 0));
  const SessionAction a = Send(StateBytes(1, 0), kStranger);
  EXPECT_EQ(a.reply, SessionReply::kNone);
  EXPECT_EQ(a.drop, DropReason::kOtherPeer);
  EXPECT_EQ(session_.counters().other_peer, 1u);
  // Same IP, other port is another peer; the run's peer still gets answers.
  EXPECT_EQ(Send(StateBytes(2, 0)).reply, SessionReply::kCommand);
}

// Spec "Run lease": another peer's HELLO during a live run is refused with
// FAULT 5 and changes nothing (this was a one-datagram hijack before).
TEST_F(SessionTest, HelloFromAnotherPeerDuringALiveRunIsBusyAndChangesNothing) {
  Send(HelloBytes(1, 0));
  Send(StateBytes(5, 1000));
  SessionAction a = Send(HelloBytes(1, 0), kStranger);
  EXPECT_FALSE(a.new_run);
  EXPECT_EQ(a.reply, SessionReply::kNone);
  EXPECT_EQ(a.hello_refused, HelloRefusal::kBusy);
  ASSERT_TRUE(a.send_fault);
  EXPECT_EQ(a.fault.code, kFaultBusy);
  EXPECT_EQ(a.to, kStranger);
  EXPECT_EQ(a.fault.header.seq, 1u);
  EXPECT_EQ(session_.peer(), kDriver);
  EXPECT_EQ(session_.runs(), 1u);
  EXPECT_EQ(session_.hello_t_ns(), 0u);
  // A burst: one FAULT 5 per second, the rest counted.
  int faults = 0;
  for (int i = 0; i < 100; ++i) faults += Send(HelloBytes(2 + i, 99), kStranger).send_fault;
  EXPECT_EQ(faults, 0);
  EXPECT_EQ(session_.counters().hellos_busy, 101u);
  EXPECT_EQ(session_.counters().busy_faults_sent, 1u);
  EXPECT_EQ(session_.counters().busy_faults_suppressed, 100u);
  // The run is still the driver's, and it renews its lease with every STATE.
  for (std::uint32_t seq = 6; seq < 30; ++seq) {
    now_ns_ += kRunLeaseNs / 2;
    EXPECT_EQ(Send(StateBytes(seq, 1000 + seq)).reply, SessionReply::kCommand);
    EXPECT_FALSE(Send(HelloBytes(1, 0), kStranger).new_run);
  }
  EXPECT_EQ(Send(StateBytes(30, 2000), kStranger).drop, DropReason::kOtherPeer);
  EXPECT_EQ(session_.latest_state().header.seq, 29u);
}

TEST_F(SessionTest, ALapsedLeaseLetsAnotherPeerOpenTheRun) {
  Send(HelloBytes(1, 0));
  Send(StateBytes(2, 1000));
  now_ns_ += kRunLeaseNs - 2000;  // 1 us before the lease ends
  EXPECT_TRUE(session_.run_live(now_ns_));
  EXPECT_FALSE(Send(HelloBytes(1, 0), kStranger).new_run);
  now_ns_ += 1000;  // the driver died 0.25 s ago
  EXPECT_FALSE(session_.run_live(now_ns_ + 1000));
  EXPECT_TRUE(Send(HelloBytes(1, 0), kStranger).new_run);
  EXPECT_EQ(session_.peer(), kStranger);
  EXPECT_EQ(Send(StateBytes(2, 0)).drop, DropReason::kOtherPeer);
  EXPECT_EQ(Send(StateBytes(2, 0), kStranger).reply, SessionReply::kCommand);
}

TEST_F(SessionTest, BeforeItsFirstStateARunIsLiveForALeaseAfterItsHello) {
  Send(HelloBytes(1, 0));
  now_ns_ += kRunLeaseNs / 2;
  EXPECT_EQ(Send(HelloBytes(1, 0), kStranger).hello_refused, HelloRefusal::kBusy);
  now_ns_ += kRunLeaseNs / 2;
  EXPECT_TRUE(Send(HelloBytes(1, 0), kStranger).new_run);
}

TEST_F(SessionTest, TheRunsOwnPeerMayRestartItsRunAtAnyTime) {
  Send(HelloBytes(1, 0));
  Send(StateBytes(2, 1000));
  const SessionAction a = Send(HelloBytes(7, 5000));
  EXPECT_TRUE(a.new_run);
  EXPECT_EQ(session_.hello_t_ns(), 5000u);
  EXPECT_EQ(session_.counters().hellos_busy, 0u);
}

// Spec "Plausibility": dropped, counted, never answered, no effect on the run.
TEST_F(SessionTest, ASeqJumpBeyond65536IsImplausible) {
  Send(HelloBytes(1, 0));
  Send(StateBytes(10, 1000));
  SessionAction a = Send(StateBytes(10 + kMaxSeqJump + 1, 2000));
  EXPECT_EQ(a.drop, DropReason::kImplausible);
  EXPECT_EQ(a.reply, SessionReply::kNone);
  EXPECT_FALSE(a.send_fault);
  EXPECT_EQ(session_.counters().implausible_seq, 1u);
  EXPECT_EQ(session_.latest_state().header.seq, 10u);
  // Exactly 65536 ahead is still plausible; the tracking went on.
  a = Send(StateBytes(10 + kMaxSeqJump, 3000));
  EXPECT_TRUE(a.state_advanced);
  EXPECT_TRUE(Send(StateBytes(11 + kMaxSeqJump, 4000)).state_advanced);
  EXPECT_EQ(session_.counters().Dropped(), 1u);
}

TEST_F(SessionTest, AClockJumpBeyond60SecondsIsImplausibleAndCannotEndTheRun) {
  Send(HelloBytes(1, 5 * kSecond));
  // Before the first STATE the HELLO's t_ns is the reference.
  SessionAction a = Send(StateBytes(1, 5 * kSecond + kMaxTimeJumpNs + 1));
  EXPECT_EQ(a.drop, DropReason::kImplausible);
  EXPECT_FALSE(session_.has_state());
  EXPECT_TRUE(Send(StateBytes(1, 6 * kSecond)).state_advanced);
  // A forged huge t_ns would have moved plant time past any duration.
  a = Send(StateBytes(2, ~std::uint64_t{0} / 2));
  EXPECT_EQ(a.drop, DropReason::kImplausible);
  EXPECT_FALSE(a.send_fault);
  EXPECT_DOUBLE_EQ(session_.plant_time(), 1.0);
  EXPECT_EQ(session_.counters().implausible_time, 2u);
  // Exactly 60 s ahead of the newest accepted STATE is plausible.
  a = Send(StateBytes(3, 6 * kSecond + kMaxTimeJumpNs));
  EXPECT_TRUE(a.state_advanced);
  EXPECT_DOUBLE_EQ(session_.plant_time(), 61.0);
}

TEST_F(SessionTest, ImplausibleStatesDoNotRenewTheLease) {
  Send(HelloBytes(1, 0));
  Send(StateBytes(1, 1000));
  for (int i = 0; i < 10; ++i) {
    now_ns_ += kRunLeaseNs / 4;
    Send(StateBytes(1000000 + i, 2000));
  }
  EXPECT_FALSE(session_.run_live(now_ns_));
  EXPECT_TRUE(Send(HelloBytes(1, 0), kStranger).new_run);
}

TEST_F(SessionTest, ShutdownPairEchoesTheNewestStateAndIsAllSafe) {
  Send(HelloBytes(1, 0));
  Send(StateBytes(41, 7000));
  Send(StateBytes(40, 6000));  // older: not the newest
  const Header h = session_.ShutdownCommandHeader();
  EXPECT_EQ(h.type, MessageType::kCommand);
  EXPECT_EQ(h.seq, 41u);
  EXPECT_EQ(h.t_ns, 7000u);
  EXPECT_EQ(h.n_act, kNAct);
  EXPECT_EQ(h.flags, kCommandFlagSafeValue);
  const FaultMessage f = session_.ShutdownFault("controller stopped");
  EXPECT_EQ(f.code, kFaultShutdown);
  EXPECT_EQ(f.header.seq, 41u);
  EXPECT_EQ(f.Reason(), "controller stopped");
  std::uint8_t buf[kMaxDatagramSize];
  EXPECT_GT(EncodeFault(f, buf, sizeof buf), 0u);
}

TEST_F(SessionTest, StateWithWrongNActIsDropped) {
  Send(HelloBytes(1, 0));
  const SessionAction a = Send(Encode(GoodState(1, 0, kNAct - 1)));
  EXPECT_EQ(a.reply, SessionReply::kNone);
  EXPECT_EQ(a.drop, DropReason::kWrongNAct);
  EXPECT_EQ(session_.counters().wrong_n_act, 1u);
}

TEST_F(SessionTest, MalformedAndWrongTypeAreDroppedByReason) {
  Send(HelloBytes(1, 0));
  Bytes b = StateBytes(2, 0);
  b[40] ^= 1;  // corrupt the payload
  SessionAction a = Send(b);
  EXPECT_EQ(a.drop, DropReason::kMalformed);
  EXPECT_EQ(a.decode, DecodeResult::kBadCrc);
  EXPECT_EQ(a.reply, SessionReply::kNone);
  EXPECT_EQ(session_.counters().malformed[static_cast<int>(DecodeResult::kBadCrc)], 1u);

  CommandMessage c;
  c.header.n_act = kNAct;
  Bytes cb(kMaxDatagramSize);
  cb.resize(EncodeCommand(c, cb.data(), cb.size()));
  a = Send(cb);
  EXPECT_EQ(a.drop, DropReason::kWrongType);
  EXPECT_EQ(session_.counters().wrong_type, 1u);
  EXPECT_EQ(session_.counters().Dropped(), 2u);
  EXPECT_FALSE(session_.has_state());
}

TEST_F(SessionTest, FirstStateSetsBaselineAndNewerAdvances) {
  Send(HelloBytes(1, 0));
  SessionAction a = Send(StateBytes(1000, 10));
  EXPECT_EQ(a.reply, SessionReply::kCommand);
  EXPECT_TRUE(a.state_advanced);
  EXPECT_EQ(a.command_header.seq, 1000u);
  EXPECT_EQ(a.command_header.t_ns, 10u);
  EXPECT_EQ(a.command_header.n_act, kNAct);
  EXPECT_EQ(a.command_header.flags, 0);
  EXPECT_EQ(session_.latest_state().header.seq, 1000u);
  a = Send(StateBytes(1001, 20));
  EXPECT_TRUE(a.state_advanced);
  EXPECT_EQ(session_.latest_state().header.seq, 1001u);
  EXPECT_EQ(session_.counters().states_newer, 2u);
}

TEST_F(SessionTest, DuplicateAndOlderAreAnsweredWithoutChangingState) {
  Send(HelloBytes(1, 0));
  Send(StateBytes(5, 5000));
  StateMessage newest = GoodState(6, 6000);
  newest.p[0] = 3.3e5;
  Send(Encode(newest));
  const double t = session_.plant_time();

  StateMessage dup = GoodState(6, 6000);
  dup.p[0] = 9e5;  // a duplicate seq with other contents must not be taken
  SessionAction a = Send(Encode(dup));
  EXPECT_EQ(a.reply, SessionReply::kCommand);
  EXPECT_FALSE(a.state_advanced);
  EXPECT_EQ(a.command_header.seq, 6u);

  a = Send(StateBytes(4, 9000));  // older seq, later clock: still ignored
  EXPECT_EQ(a.reply, SessionReply::kCommand);
  EXPECT_FALSE(a.state_advanced);
  EXPECT_EQ(a.command_header.seq, 4u);      // echoes the datagram answered
  EXPECT_EQ(a.command_header.t_ns, 9000u);

  EXPECT_EQ(session_.latest_state().header.seq, 6u);
  EXPECT_EQ(session_.latest_state().p[0], 3.3e5);
  EXPECT_EQ(session_.plant_time(), t);
  EXPECT_EQ(session_.counters().states_duplicate, 1u);
  EXPECT_EQ(session_.counters().states_older, 1u);
}

TEST_F(SessionTest, SeqWrapsAroundAt2To32) {
  Send(HelloBytes(1, 0));
  Send(StateBytes(0xFFFFFFFEu, 1));
  EXPECT_TRUE(Send(StateBytes(0xFFFFFFFFu, 2)).state_advanced);
  EXPECT_TRUE(Send(StateBytes(0u, 3)).state_advanced);
  EXPECT_TRUE(Send(StateBytes(1u, 4)).state_advanced);
  EXPECT_FALSE(Send(StateBytes(0xFFFFFFFFu, 5)).state_advanced);  // older across the wrap
  EXPECT_EQ(session_.latest_state().header.seq, 1u);
}

TEST_F(SessionTest, TimeBaseIsTheHelloAndTimeNeverMovesBackwards) {
  Send(HelloBytes(1, 1000000000));  // driver clock at 1 s
  EXPECT_EQ(session_.plant_time(), 0.0);
  Send(StateBytes(1, 1500000000));
  EXPECT_DOUBLE_EQ(session_.plant_time(), 0.5);
  Send(StateBytes(2, 1250000000));  // newer seq, earlier clock
  EXPECT_EQ(session_.latest_state().header.seq, 2u);
  EXPECT_DOUBLE_EQ(session_.plant_time(), 0.5);
  Send(StateBytes(3, 500000000));   // before the HELLO: t < 0
  EXPECT_DOUBLE_EQ(session_.plant_time(), 0.5);
  Send(StateBytes(4, 3000000000));
  EXPECT_DOUBLE_EQ(session_.plant_time(), 2.0);
}

TEST_F(SessionTest, NewHelloResetsTimeBaseAndSequenceTracking) {
  Send(HelloBytes(1, 0));
  Send(StateBytes(100, 5 * kSecond));
  EXPECT_DOUBLE_EQ(session_.plant_time(), 5.0);
  const SessionAction h = Send(HelloBytes(2, 10 * kSecond));
  EXPECT_TRUE(h.new_run);
  EXPECT_EQ(session_.plant_time(), 0.0);
  EXPECT_FALSE(session_.has_state());
  // seq 3 is "older" than 100, but the new run takes it as its baseline.
  EXPECT_TRUE(Send(StateBytes(3, 11 * kSecond)).state_advanced);
  EXPECT_DOUBLE_EQ(session_.plant_time(), 1.0);
  EXPECT_EQ(session_.runs(), 2u);
}

TEST_F(SessionTest, BadSensorEpisodeEmitsFault1OncePerActuator) {
  Send(HelloBytes(1, 0));
  StateMessage s = GoodState(1, 0);
  s.valid[1] = false;
  SessionAction a = Send(Encode(s));
  EXPECT_EQ(a.reply, SessionReply::kCommand);
  EXPECT_EQ(a.safe_mask, 0b010u);
  EXPECT_EQ(a.command_header.flags, kCommandFlagSafeValue);
  ASSERT_TRUE(a.send_fault);
  EXPECT_EQ(a.fault.code, kFaultBadSensor);
  EXPECT_EQ(a.fault.header.seq, 1u);
  EXPECT_NE(a.fault.Reason().find(" 1"), std::string_view::npos) << a.fault.Reason();

  // Same episode continues (actuator 1 still bad), actuator 2 starts one
  // (a second later: FAULT 1 is rate-limited, see Fault1IsRateLimited...).
  now_ns_ += kSecond;
  s = GoodState(2, 0);
  s.valid[1] = false;
  s.p[2] = -1.0;
  a = Send(Encode(s));
  EXPECT_EQ(a.safe_mask, 0b110u);
  ASSERT_TRUE(a.send_fault);
  EXPECT_NE(a.fault.Reason().find(" 2"), std::string_view::npos);
  EXPECT_EQ(a.fault.Reason().find(" 1"), std::string_view::npos) << a.fault.Reason();

  // Still bad, no new episode: no FAULT.
  s.header.seq = 3;
  a = Send(Encode(s));
  EXPECT_EQ(a.safe_mask, 0b110u);
  EXPECT_FALSE(a.send_fault);

  // A duplicate of a good state changes nothing: still the same episodes.
  a = Send(StateBytes(3, 0));
  EXPECT_FALSE(a.send_fault);
  EXPECT_EQ(a.safe_mask, 0b110u);

  // Good again: episodes end, no FAULT.
  a = Send(StateBytes(4, 0));
  EXPECT_EQ(a.safe_mask, 0u);
  EXPECT_EQ(a.command_header.flags, 0);
  EXPECT_FALSE(a.send_fault);

  // Bad again: a new episode, a new FAULT.
  now_ns_ += kSecond;
  s.header.seq = 5;
  s.p[2] = 2e5;
  a = Send(Encode(s));
  EXPECT_EQ(a.safe_mask, 0b010u);
  EXPECT_TRUE(a.send_fault);
  EXPECT_EQ(session_.counters().bad_sensor_episodes, 3u);
  EXPECT_EQ(session_.counters().bad_sensor_faults_sent, 3u);
}

TEST_F(SessionTest, EveryBadSensorConditionIsDetected) {
  Send(HelloBytes(1, 0));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::uint32_t seq = 1;
  auto mask_of = [&](auto mutate) {
    StateMessage s = GoodState(seq++, 0);
    mutate(s);
    const std::uint64_t m = Send(Encode(s)).safe_mask;
    Send(StateBytes(seq++, 0));  // end the episode between cases
    return m;
  };
  EXPECT_EQ(mask_of([](StateMessage&) {}), 0u);
  EXPECT_EQ(mask_of([](StateMessage& s) { s.valid[0] = false; }), 0b001u);
  EXPECT_EQ(mask_of([&](StateMessage& s) { s.p[1] = nan; }), 0b010u);
  EXPECT_EQ(mask_of([&](StateMessage& s) { s.v[2] = inf; }), 0b100u);
  EXPECT_EQ(mask_of([&](StateMessage& s) { s.v_dot[0] = -inf; }), 0b001u);
  EXPECT_EQ(mask_of([](StateMessage& s) { s.p[1] = 0.0; }), 0b010u);
  EXPECT_EQ(mask_of([](StateMessage& s) { s.v[2] = -1e-6; }), 0b100u);
  EXPECT_EQ(mask_of([](StateMessage& s) { s.v[2] = 0.0; }), 0b100u);
  EXPECT_EQ(mask_of([](StateMessage& s) { s.v_dot[1] = -1.0; }), 0u);  // v_dot may be negative
  EXPECT_EQ(mask_of([](StateMessage& s) { s.p_c = 0.0; }), 0b111u);
  EXPECT_EQ(mask_of([&](StateMessage& s) { s.p_r = nan; }), 0b111u);
  EXPECT_EQ(mask_of([](StateMessage& s) { s.p_r = -1.0; }), 0b111u);
}

TEST(ProtocolSessionWide, AllSixtyFourActuatorsCanBeBad) {
  SessionSettings settings;
  settings.n_act = 64;
  ProtocolSession session(settings);
  Bytes h = HelloBytes(1, 0, 64);
  session.Handle(h.data(), h.size(), kDriver, 0);
  StateMessage s = GoodState(1, 0, 64);
  s.p_c = -1.0;
  const Bytes b = Encode(s);
  const SessionAction a = session.Handle(b.data(), b.size(), kDriver, 1);
  EXPECT_EQ(a.safe_mask, ~std::uint64_t{0});
  ASSERT_TRUE(a.send_fault);
  EXPECT_LE(a.fault.reason_len, kMaxReasonLength);
  EXPECT_EQ(session.counters().bad_sensor_episodes, 64u);
}

TEST_F(SessionTest, DropFault4IsRateLimitedToOnePerSecond) {
  const Bytes stray = StateBytes(7, 0);  // no run yet: every one is a drop
  SessionAction a = session_.Handle(stray.data(), stray.size(), kDriver, 0);
  ASSERT_TRUE(a.send_fault);
  EXPECT_EQ(a.fault.code, kFaultProtocolError);
  EXPECT_EQ(a.fault.header.seq, 7u);  // authentic header: seq echoed
  EXPECT_EQ(a.to, kDriver);
  for (std::int64_t t = 1; t < kSecond; t += kSecond / 10) {
    a = session_.Handle(stray.data(), stray.size(), kDriver, t);
    EXPECT_FALSE(a.send_fault) << t;
    EXPECT_EQ(a.drop, DropReason::kNoRun);
  }
  const Bytes garbage = {1, 2, 3};
  a = session_.Handle(garbage.data(), garbage.size(), kStranger, kSecond - 1);
  EXPECT_FALSE(a.send_fault);  // the limit spans every drop reason and source
  a = session_.Handle(garbage.data(), garbage.size(), kStranger, kSecond);
  ASSERT_TRUE(a.send_fault);
  EXPECT_EQ(a.fault.header.seq, 0u);  // nothing authentic to echo
  EXPECT_EQ(a.to, kStranger);
  EXPECT_EQ(session_.counters().protocol_faults_sent, 2u);
  EXPECT_EQ(session_.counters().protocol_faults_suppressed, 11u);
  EXPECT_EQ(session_.counters().no_run, 11u);
  EXPECT_EQ(session_.counters().malformed[static_cast<int>(DecodeResult::kTooShort)], 2u);
}

TEST_F(SessionTest, Fault1IsRateLimitedAndHeldBackEpisodesAreReportedLater) {
  Send(HelloBytes(1, 0));
  // A sensor flapping every tick: one FAULT 1 per second, not one per episode.
  std::uint32_t seq = 1;
  int faults = 0;
  for (int i = 0; i < 100; ++i) {
    StateMessage s = GoodState(seq++, 0);
    s.valid[0] = i % 2 != 0;
    now_ns_ += kSecond / 200 - 1000;  // 200 Hz
    faults += Send(Encode(s)).send_fault;
  }
  EXPECT_EQ(session_.counters().bad_sensor_episodes, 50u);
  EXPECT_EQ(faults, 1);  // 0.5 s: the first episode only
  EXPECT_EQ(session_.counters().bad_sensor_faults_sent, 1u);
  EXPECT_EQ(session_.counters().bad_sensor_faults_suppressed, 49u);

  // The limit is per actuator: another actuator's episode is reported at
  // once, naming only it, and saying how many were held back meanwhile.
  StateMessage s = GoodState(seq++, 0);
  s.p[1] = -1.0;
  SessionAction a = Send(Encode(s));
  ASSERT_TRUE(a.send_fault);
  EXPECT_NE(a.fault.Reason().find("actuators 1"), std::string_view::npos) << a.fault.Reason();
  EXPECT_NE(a.fault.Reason().find("49 episode(s) held back"), std::string_view::npos) << a.fault.Reason();
  // Actuator 0 starts again within its second: held back; it lasts, so it
  // is reported once its limit opens, with the count; actuator 1 (still
  // bad, already reported) is not named again.
  s = GoodState(seq++, 0);
  s.p[1] = -1.0;
  s.valid[0] = false;
  EXPECT_FALSE(Send(Encode(s)).send_fault);
  now_ns_ += kSecond;
  s.header.seq = seq++;
  a = Send(Encode(s));
  ASSERT_TRUE(a.send_fault);
  EXPECT_NE(a.fault.Reason().find("1 episode(s) held back"), std::string_view::npos) << a.fault.Reason();
  EXPECT_NE(a.fault.Reason().find("actuators 0"), std::string_view::npos) << a.fault.Reason();
  EXPECT_EQ(a.fault.Reason().find(" 1", a.fault.Reason().find("actuators")), std::string_view::npos)
      << a.fault.Reason();
  EXPECT_EQ(a.safe_mask, 0b011u);
  // Nothing held back since: the next report has no count.
  now_ns_ += kSecond;
  s = GoodState(seq++, 0);
  Send(Encode(s));
  s.header.seq = seq++;
  s.valid[2] = false;
  a = Send(Encode(s));
  ASSERT_TRUE(a.send_fault);
  EXPECT_EQ(a.fault.Reason().find("held back"), std::string_view::npos) << a.fault.Reason();
}

TEST_F(SessionTest, Fault1IsAtMostOncePerActuatorPerSecond) {
  Send(HelloBytes(1, 0));
  // Three actuators flap out of phase at 200 Hz for 3 s: at most 3 FAULT 1s
  // per actuator-second, each naming actuators whose limit was open.
  std::uint32_t seq = 1;
  std::array<std::int64_t, kNAct> last{};
  std::array<int, kNAct> reports{};
  for (int i = 0; i < 600; ++i) {
    StateMessage s = GoodState(seq++, 0);
    for (int k = 0; k < kNAct; ++k) s.valid[k] = (i + k) % 3 != 0;
    now_ns_ += kSecond / 200 - 1000;
    const SessionAction a = Send(Encode(s));
    if (!a.send_fault) continue;
    const std::string_view r = a.fault.Reason();
    const std::string_view list = r.substr(r.find("actuators") + 9);
    for (int k = 0; k < kNAct; ++k) {
      if (list.find(" " + std::to_string(k)) == std::string_view::npos) continue;
      if (reports[k]++ > 0) {
        EXPECT_GE(now_ns_ - last[k], kSecond) << k;
      }
      last[k] = now_ns_;
    }
  }
  for (int k = 0; k < kNAct; ++k) {
    EXPECT_GE(reports[k], 2) << k;
    EXPECT_LE(reports[k], 3) << k;
  }
}

TEST_F(SessionTest, FaultsAreNeverAnsweredAndOnlyThePeersCount) {
  // Before any run, and from a stranger during one: ignored, counted, no reply.
  const FaultMessage f = MakeFault(kFaultWatchdog, 3, kNAct, 0, "watchdog");
  Bytes b(kMaxDatagramSize);
  b.resize(EncodeFault(f, b.data(), b.size()));
  SessionAction a = Send(b);
  EXPECT_FALSE(a.fault_received);
  EXPECT_FALSE(a.send_fault);
  EXPECT_EQ(a.drop, DropReason::kOtherPeer);
  Send(HelloBytes(1, 0));
  a = Send(b, kStranger);
  EXPECT_FALSE(a.fault_received);
  EXPECT_FALSE(a.send_fault);
  EXPECT_EQ(session_.counters().faults_other_peer, 2u);
  EXPECT_EQ(session_.counters().faults_received, 0u);
  // The peer's FAULT with a wrong n_act is dropped, but not answered either
  // (a FAULT for a FAULT could ping-pong between two ends).
  const FaultMessage g = MakeFault(kFaultWatchdog, 3, kNAct + 1, 0, "watchdog");
  Bytes c(kMaxDatagramSize);
  c.resize(EncodeFault(g, c.data(), c.size()));
  a = Send(c);
  EXPECT_EQ(a.drop, DropReason::kWrongNAct);
  EXPECT_FALSE(a.send_fault);
  EXPECT_EQ(session_.counters().protocol_faults_sent, 0u);
  // The peer's own FAULT counts.
  EXPECT_TRUE(Send(b).fault_received);
  EXPECT_EQ(session_.counters().faults_received, 1u);
  EXPECT_EQ(session_.counters().Dropped(), 3u);
}

TEST_F(SessionTest, StrangersStatesNeverChangeTheRun) {
  Send(HelloBytes(1, 0));
  Send(StateBytes(5, 1000));
  // A stranger replays newer STATEs with other readings: dropped, counted,
  // no COMMAND (at most the rate-limited FAULT 4), and the run's state and
  // time stay the peer's.
  StateMessage forged = GoodState(500, 9000000000ull);
  forged.p[0] = 5e5;
  int faults = 0;
  for (int i = 0; i < 50; ++i) {
    const SessionAction a = Send(Encode(forged), kStranger);
    EXPECT_EQ(a.reply, SessionReply::kNone);
    EXPECT_EQ(a.drop, DropReason::kOtherPeer);
    faults += a.send_fault;
  }
  EXPECT_EQ(faults, 1);
  EXPECT_EQ(session_.counters().other_peer, 50u);
  EXPECT_EQ(session_.latest_state().header.seq, 5u);
  EXPECT_DOUBLE_EQ(session_.plant_time(), 1e-6);
  const SessionAction a = Send(StateBytes(6, 2000));
  EXPECT_EQ(a.reply, SessionReply::kCommand);
  EXPECT_TRUE(a.state_advanced);  // 6 is newer than the peer's 5 (the stranger's 500 never counted)
}

TEST_F(SessionTest, FaultFromDriverIsRecordedNotAnswered) {
  Send(HelloBytes(1, 0));
  const FaultMessage f = MakeFault(kFaultWatchdog, 12, kNAct, 0, "no command for 3 ticks");
  Bytes b(kMaxDatagramSize);
  b.resize(EncodeFault(f, b.data(), b.size()));
  const SessionAction a = Send(b);
  EXPECT_EQ(a.reply, SessionReply::kNone);
  EXPECT_FALSE(a.send_fault);
  EXPECT_TRUE(a.fault_received);
  EXPECT_EQ(session_.last_fault_received().code, kFaultWatchdog);
  EXPECT_EQ(session_.last_fault_received().Reason(), "no command for 3 ticks");
  EXPECT_EQ(session_.counters().faults_received, 1u);
}

TEST(ProtocolSessionNames, DropReasonNames) {
  EXPECT_STREQ(DropReasonName(DropReason::kNone), "none");
  EXPECT_STREQ(DropReasonName(DropReason::kOtherPeer), "other_peer");
  EXPECT_STREQ(DropReasonName(DropReason::kWrongNAct), "wrong_n_act");
}


// One tick (issue 12): a controller planning at dt refuses a run at another rate.
TEST(ProtocolSessionTick, AHelloAtAnotherRateThanTheProblemsDtIsRefusedNamingBoth) {
  SessionSettings st;
  st.n_act = kNAct;
  st.rate_hz = 400.0;
  st.tick_s = 0.0025;
  ProtocolSession session(st);
  HelloMessage m;
  m.header.n_act = kNAct;
  m.rate_hz = 200.0;
  Bytes b(kMaxDatagramSize);
  b.resize(EncodeHello(m, b.data(), b.size()));
  SessionAction a = session.Handle(b.data(), b.size(), kDriver, 0);
  EXPECT_FALSE(a.new_run);
  EXPECT_EQ(a.hello_refused, HelloRefusal::kWrongRate);
  ASSERT_TRUE(a.send_fault);
  EXPECT_EQ(a.fault.code, kFaultProtocolError);
  EXPECT_EQ(a.fault.Reason(),
            "problem dt 0.0025 s but the run ticks at 200 Hz (0.005 s): set horizon.dt: 0.005 or run the rig at 400 Hz");
  EXPECT_EQ(session.counters().hellos_wrong_rate, 1u);
  EXPECT_FALSE(session.in_run());
  // Within 1e-9 relative: the same tick.
  m.rate_hz = 400.0 * (1 + 5e-10);
  b.resize(kMaxDatagramSize);
  b.resize(EncodeHello(m, b.data(), b.size()));
  EXPECT_TRUE(session.Handle(b.data(), b.size(), kDriver, 1).new_run);
  // A non-positive rate is named as such.
  m.rate_hz = 0.0;
  b.resize(kMaxDatagramSize);
  b.resize(EncodeHello(m, b.data(), b.size()));
  a = session.Handle(b.data(), b.size(), kStranger, 2 * kSecond);
  ASSERT_TRUE(a.send_fault);
  EXPECT_NE(a.fault.Reason().find("not a positive rate"), std::string_view::npos) << a.fault.Reason();
}

// Driver side of "Run lease, reconnect and shutdown", on a fake clock.
constexpr std::int64_t kMs = 1000000;

TEST(DriverLink, OpensWithHelloRetriesAfterHalfASecondAndSoonerWhenBusy) {
  DriverLink link;
  EXPECT_TRUE(link.HelloDue(0));
  link.HelloSent(0, 0);
  EXPECT_FALSE(link.HelloDue(499 * kMs));
  EXPECT_TRUE(link.HelloDue(500 * kMs));
  link.HelloSent(1, 500 * kMs);
  // FAULT 5: the next HELLO 0.25 s later, not 0.5 s.
  EXPECT_FALSE(link.OnFault(MakeFault(kFaultBusy, 1, 1, 0, "busy"), 510 * kMs));
  EXPECT_EQ(link.busy_faults(), 1u);
  EXPECT_FALSE(link.HelloDue(759 * kMs));
  EXPECT_TRUE(link.HelloDue(760 * kMs));
  link.HelloSent(2, 760 * kMs);
  // Busy once: every retry follows 0.25 s later (FAULT 5 is rate-limited,
  // so most retries hear nothing).
  EXPECT_FALSE(link.HelloDue(1009 * kMs));
  EXPECT_TRUE(link.HelloDue(1010 * kMs));
  EXPECT_FALSE(link.OnHelloReply(7));  // not one of ours
  EXPECT_FALSE(link.connected());
  EXPECT_TRUE(link.OnHelloReply(1));   // a reply to an earlier retry counts
  EXPECT_TRUE(link.connected());
  EXPECT_FALSE(link.HelloDue(10000 * kMs));
  EXPECT_EQ(link.reconnects(), 0u);
}

TEST(DriverLink, ReconnectsOnStateBeforeHelloAtMostEveryHalfSecond) {
  DriverLink link;
  link.HelloSent(0, 0);
  ASSERT_TRUE(link.OnHelloReply(0));
  link.OnTick(true);
  // A FAULT 4 of another kind does not start a reconnect; "STATE before HELLO" does.
  link.OnFault(MakeFault(kFaultProtocolError, 0, 1, 0, "dropped: n_act differs"), kMs);
  EXPECT_FALSE(link.reconnecting());
  link.OnFault(MakeFault(kFaultProtocolError, 0, 1, 0, "dropped: STATE before HELLO"), kMs);
  EXPECT_TRUE(link.reconnecting());
  EXPECT_TRUE(link.HelloDue(kMs));
  link.HelloSent(1, kMs);
  EXPECT_FALSE(link.HelloDue(kMs + 499 * kMs));
  EXPECT_TRUE(link.HelloDue(kMs + 500 * kMs));
  link.HelloSent(2, kMs + 500 * kMs);
  EXPECT_TRUE(link.OnHelloReply(2));
  EXPECT_FALSE(link.reconnecting());
  EXPECT_EQ(link.reconnects(), 1u);
}

TEST(DriverLink, ReconnectsAfterTwentyUnservedTicksAndAValidCommandEndsIt) {
  DriverLink link;
  link.HelloSent(0, 0);
  ASSERT_TRUE(link.OnHelloReply(0));
  for (int i = 0; i < 19; ++i) link.OnTick(false);
  EXPECT_FALSE(link.HelloDue(kSecond));
  link.OnTick(false);
  EXPECT_TRUE(link.reconnecting());
  EXPECT_TRUE(link.HelloDue(kSecond));
  link.HelloSent(1, kSecond);
  link.OnTick(true);  // the old controller answers again (in time or late)
  EXPECT_FALSE(link.reconnecting());
  EXPECT_FALSE(link.HelloDue(3 * kSecond));
}

TEST(DriverLink, ShutdownIsReportedAndAReconnectClearsIt) {
  DriverLink link;
  link.HelloSent(0, 0);
  ASSERT_TRUE(link.OnHelloReply(0));
  EXPECT_TRUE(link.OnFault(MakeFault(kFaultShutdown, 0, 1, 0, "controller stopped"), kMs));
  EXPECT_TRUE(link.shutdown_received());
  for (int i = 0; i < 20; ++i) link.OnTick(false);
  ASSERT_TRUE(link.HelloDue(kSecond));
  link.HelloSent(1, kSecond);
  EXPECT_TRUE(link.OnHelloReply(1));
  EXPECT_FALSE(link.shutdown_received());
}

TEST(DriverLink, RejectsInvalidSettings) {
  DriverLinkSettings s;
  s.busy_retry_ns = 0;
  EXPECT_THROW(DriverLink{s}, std::invalid_argument);
  s = DriverLinkSettings{};
  s.reconnect_after_ticks = 0;
  EXPECT_THROW(DriverLink{s}, std::invalid_argument);
}

}  // namespace
}  // namespace pneuma
