// Controller-side protocol rules (spec: opening a run, time base, sequence
// numbers, validity), driven through raw datagrams as a socket would.
#include "pneuma/hardware/protocol/protocol_session.h"

#include <gtest/gtest.h>

#include <cmath>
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

TEST_F(SessionTest, NewHelloFromAnotherPeerMovesTheRun) {
  Send(HelloBytes(1, 0));
  Send(HelloBytes(1, 0), kStranger);
  EXPECT_EQ(Send(StateBytes(2, 0)).drop, DropReason::kOtherPeer);
  EXPECT_EQ(Send(StateBytes(2, 0), kStranger).reply, SessionReply::kCommand);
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

  // An episode held back that lasts is reported once the limit allows,
  // naming its actuator; one that ended by then is not (the COMMAND flags
  // carried it).
  now_ns_ += kSecond;
  StateMessage s = GoodState(seq++, 0);
  s.p[1] = -1.0;
  ASSERT_TRUE(Send(Encode(s)).send_fault);  // actuator 1, at once
  s = GoodState(seq++, 0);
  s.p[1] = -1.0;
  s.p[2] = std::numeric_limits<double>::quiet_NaN();  // actuator 2 starts, held back
  EXPECT_FALSE(Send(Encode(s)).send_fault);
  now_ns_ += kSecond;
  s.header.seq = seq++;
  const SessionAction a = Send(Encode(s));  // still bad, limit open: reported now
  ASSERT_TRUE(a.send_fault);
  EXPECT_NE(a.fault.Reason().find(" 2"), std::string_view::npos) << a.fault.Reason();
  EXPECT_EQ(a.fault.Reason().find(" 1"), std::string_view::npos) << a.fault.Reason();
  EXPECT_EQ(a.safe_mask, 0b110u);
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

}  // namespace
}  // namespace pneuma
