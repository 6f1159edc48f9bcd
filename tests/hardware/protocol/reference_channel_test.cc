// The reference channel's rules (docs/reference-channel.md), one test per
// rule: every validity check answered by a FAULT 4 naming it, the seq rule,
// the commander lease (FAULT 5), "now" and the ACK's clock, authentication.
#include "pneuma/hardware/protocol/reference_channel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace pneuma {
namespace {

using Bytes = std::vector<std::uint8_t>;

constexpr PeerAddress kCommander{kLoopbackIp, 40001};
constexpr PeerAddress kOther{kLoopbackIp, 40002};
constexpr std::int64_t kSecond = 1000000000;

// A heap-held message: a REFERENCE is 65 kB.
std::unique_ptr<ReferenceMessage> Pressure(std::uint32_t seq, int n_act = 2, int n_points = 1, double p = 3e5) {
  auto m = std::make_unique<ReferenceMessage>();
  m->header.seq = seq;
  m->header.n_act = static_cast<std::uint16_t>(n_act);
  m->mode = kReferenceModePressure;
  m->n_points = static_cast<std::uint16_t>(n_points);
  m->t_start = 1.0;
  m->dt = 0.1;
  for (int i = 0; i < n_points * n_act; ++i) m->values[i] = p;
  return m;
}

Bytes Encode(const ReferenceMessage& m, const AuthKey* key = nullptr) {
  Bytes b(kMaxReferenceWireSize);
  b.resize(EncodeReference(m, b.data(), b.size(), key));
  EXPECT_FALSE(b.empty());
  return b;
}

class ReferenceChannelTest : public ::testing::Test {
 protected:
  ReferenceAction Send(const ReferenceMessage& m, std::int64_t now = 0, PeerAddress from = kCommander) {
    const Bytes b = Encode(m, settings_.key);
    return channel().Handle(b.data(), b.size(), from, now, run_);
  }
  ReferenceChannel& channel() {
    if (!channel_) channel_ = std::make_unique<ReferenceChannel>(settings_);
    return *channel_;
  }
  // Expects a FAULT 4 whose reason contains `what`, and no change.
  void ExpectInvalid(const ReferenceMessage& m, const std::string& what) {
    const std::uint64_t accepted = channel().counters().accepted;
    const ReferenceAction a = Send(m);
    EXPECT_EQ(a.verdict, ReferenceVerdict::kInvalid) << what;
    EXPECT_FALSE(a.send_ack);
    ASSERT_TRUE(a.send_fault) << what;
    EXPECT_EQ(a.fault.code, kFaultProtocolError);
    EXPECT_EQ(a.fault.header.seq, m.header.seq);
    EXPECT_NE(std::string(a.fault.Reason()).find(what), std::string::npos) << a.fault.Reason();
    EXPECT_EQ(channel().counters().accepted, accepted);
  }

  ReferenceChannelSettings settings_{2};
  ReferenceRunView run_{true, 3.0};
  std::unique_ptr<ReferenceChannel> channel_;
};

TEST_F(ReferenceChannelTest, ValidReferenceIsAcknowledgedWithThePlantClock) {
  auto m = Pressure(1);
  const ReferenceAction a = Send(*m, 42);
  EXPECT_EQ(a.verdict, ReferenceVerdict::kAccepted);
  ASSERT_TRUE(a.send_ack);
  EXPECT_FALSE(a.send_fault);
  EXPECT_EQ(a.ack.header.seq, 1u);
  EXPECT_EQ(a.ack.header.t_ns, 42u);
  EXPECT_EQ(a.ack.t_plant, 3.0);
  EXPECT_EQ(a.ack.t_start, 1.0);
  EXPECT_EQ(a.to, kCommander);
  EXPECT_EQ(channel().accepted().values[1], 3e5);
  EXPECT_EQ(channel().counters().accepted, 1u);
}

TEST_F(ReferenceChannelTest, NegativeTStartMeansNow) {
  auto m = Pressure(1);
  m->t_start = -1.0;
  const ReferenceAction a = Send(*m);
  EXPECT_EQ(a.ack.t_start, 3.0);
  EXPECT_EQ(channel().accepted().t_start, 3.0);
}

TEST_F(ReferenceChannelTest, BeforeAnyRunTPlantIsNegativeAndNowIsTheRunOrigin) {
  run_ = {false, 0.0};
  auto m = Pressure(1);
  m->t_start = -0.5;
  const ReferenceAction a = Send(*m);
  EXPECT_EQ(a.verdict, ReferenceVerdict::kAccepted);
  EXPECT_LT(a.ack.t_plant, 0.0);
  EXPECT_EQ(a.ack.t_start, 0.0);
}

TEST_F(ReferenceChannelTest, BadModeIsRefused) {
  auto m = Pressure(1);
  m->mode = 3;
  ExpectInvalid(*m, "mode 3");
  m->mode = 0;
  ExpectInvalid(*m, "mode 0");
}

TEST_F(ReferenceChannelTest, TorqueModeNeedsAnEvenNAct) {
  settings_.n_act = 3;
  auto m = Pressure(1, 3);
  m->mode = kReferenceModeTorque;
  m->values[0] = 1.0;  // tau; the other channels are pressures
  ExpectInvalid(*m, "even n_act");
}

TEST_F(ReferenceChannelTest, TorqueModeChecksTorqueAndCoContraction) {
  auto m = Pressure(1);
  m->mode = kReferenceModeTorque;
  m->values[0] = 100.0;  // tau at the limit: valid
  m->values[1] = 4e5;    // p_cc
  EXPECT_EQ(Send(*m).verdict, ReferenceVerdict::kAccepted);
  auto over = Pressure(2);
  over->mode = kReferenceModeTorque;
  over->values[0] = -100.5;
  ExpectInvalid(*over, "torque -100.5 N m");
  over->values[0] = 0.0;
  over->values[1] = 0.0;  // p_cc not positive
  ExpectInvalid(*over, "joint 0: pressure 0 Pa");
}

TEST_F(ReferenceChannelTest, NonFiniteValuesAreRefused) {
  for (double bad : {std::nan(""), std::numeric_limits<double>::infinity()}) {
    auto m = Pressure(1, 2, 3);
    m->values[5] = bad;
    ExpectInvalid(*m, "point 2 channel 1: value not finite");
    auto t = Pressure(1);
    t->t_start = bad;
    ExpectInvalid(*t, "t_start not finite");
    auto d = Pressure(1, 2, 2);
    d->dt = bad;
    ExpectInvalid(*d, "dt");
  }
}

TEST_F(ReferenceChannelTest, PressuresOutsideTheRangeAreRefused) {
  for (double p : {0.0, -1.0, 2e6 + 1}) {
    auto m = Pressure(1, 2, 1, p);
    ExpectInvalid(*m, "outside (0, 2e6]");
  }
  auto edge = Pressure(1, 2, 1, 2e6);
  EXPECT_EQ(Send(*edge).verdict, ReferenceVerdict::kAccepted);
}

TEST_F(ReferenceChannelTest, NPointsOutOf1To4096IsRefused) {
  settings_.n_act = 1;
  auto zero = Pressure(1, 1, 0);
  ExpectInvalid(*zero, "n_points 0");
  auto many = Pressure(1, 1, 4097);
  ExpectInvalid(*many, "n_points 4097");
  auto most = Pressure(1, 1, 4096);
  EXPECT_EQ(Send(*most).verdict, ReferenceVerdict::kAccepted);
}

TEST_F(ReferenceChannelTest, NonPositiveDtIsRefused) {
  for (double dt : {0.0, -0.01}) {
    auto m = Pressure(1, 2, 2);
    m->dt = dt;
    ExpectInvalid(*m, "dt");
    auto one = Pressure(1, 2, 1);
    one->dt = dt;  // the spec asks dt > 0 even for one point
    ExpectInvalid(*one, "dt");
  }
}

TEST_F(ReferenceChannelTest, WrongNActIsRefusedNamingTheExpectedOne) {
  auto m = Pressure(1, 3);
  ExpectInvalid(*m, "controller expects 2");
}

TEST_F(ReferenceChannelTest, BadLengthIsDroppedWithARateLimitedFault) {
  Bytes b = Encode(*Pressure(1));
  b.pop_back();
  ReferenceAction a = channel().Handle(b.data(), b.size(), kCommander, 0, run_);
  EXPECT_EQ(a.verdict, ReferenceVerdict::kDropped);
  EXPECT_EQ(a.decode, DecodeResult::kBadPayloadLength);
  ASSERT_TRUE(a.send_fault);
  EXPECT_EQ(a.fault.code, kFaultProtocolError);
  a = channel().Handle(b.data(), b.size(), kCommander, 1, run_);
  EXPECT_FALSE(a.send_fault);  // within the second
  a = channel().Handle(b.data(), b.size(), kCommander, kSecond + 1, run_);
  EXPECT_TRUE(a.send_fault);
  EXPECT_EQ(channel().counters().malformed, 3u);
  EXPECT_EQ(channel().counters().accepted, 0u);
}

TEST_F(ReferenceChannelTest, OtherTypesAreDroppedAndFaultsNeverAnswered) {
  Bytes b(kMaxWireDatagramSize);
  b.resize(EncodeFault(MakeFault(kFaultBusy, 1, 2, 0, "x"), b.data(), b.size()));
  ReferenceAction a = channel().Handle(b.data(), b.size(), kCommander, 0, run_);
  EXPECT_EQ(a.verdict, ReferenceVerdict::kDropped);
  EXPECT_FALSE(a.send_fault);
  ReferenceAckMessage ack;
  ack.header.n_act = 2;
  b.resize(kMaxWireDatagramSize);
  b.resize(EncodeReferenceAck(ack, b.data(), b.size()));
  a = channel().Handle(b.data(), b.size(), kCommander, 0, run_);
  EXPECT_EQ(a.verdict, ReferenceVerdict::kDropped);
  EXPECT_TRUE(a.send_fault);
  EXPECT_EQ(channel().counters().wrong_type, 2u);
}

TEST_F(ReferenceChannelTest, StaleSeqResendsTheLastAckAndChangesNothing) {
  auto first = Pressure(10, 2, 1, 3e5);
  const ReferenceAction a1 = Send(*first, 100);
  ASSERT_EQ(a1.verdict, ReferenceVerdict::kAccepted);
  run_.plant_time = 4.0;  // the clock moved: a fresh ACK would say so
  for (std::uint32_t seq : {10u, 9u, 0u}) {
    auto stale = Pressure(seq, 2, 1, 5e5);
    const ReferenceAction a = Send(*stale, 200);
    EXPECT_EQ(a.verdict, ReferenceVerdict::kRepeated) << seq;
    ASSERT_TRUE(a.send_ack);
    EXPECT_EQ(a.ack.header.seq, 10u);
    EXPECT_EQ(a.ack.header.t_ns, 100u);
    EXPECT_EQ(a.ack.t_plant, 3.0);
    EXPECT_EQ(channel().accepted().values[0], 3e5);  // nothing changed
  }
  // A newer seq is applied again.
  auto newer = Pressure(11, 2, 1, 5e5);
  EXPECT_EQ(Send(*newer, 300).verdict, ReferenceVerdict::kAccepted);
  EXPECT_EQ(channel().accepted().values[0], 5e5);
  EXPECT_EQ(channel().counters().repeated, 3u);
}

TEST_F(ReferenceChannelTest, AStaleReferenceDoesNotRenewTheLease) {
  auto a = Pressure(5);
  ASSERT_EQ(Send(*a, 0).verdict, ReferenceVerdict::kAccepted);
  EXPECT_EQ(Send(*a, kSecond - 10).verdict, ReferenceVerdict::kRepeated);
  auto b = Pressure(1, 2, 1, 6e5);
  EXPECT_EQ(Send(*b, kSecond + 1, kOther).verdict, ReferenceVerdict::kAccepted);
}

TEST_F(ReferenceChannelTest, SeqWrapsAround) {
  auto last = Pressure(0xFFFFFFFFu);
  ASSERT_EQ(Send(*last).verdict, ReferenceVerdict::kAccepted);
  auto wrapped = Pressure(0);
  EXPECT_EQ(Send(*wrapped).verdict, ReferenceVerdict::kAccepted);
}

TEST_F(ReferenceChannelTest, SecondCommanderIsBusyWhileTheFirstIsLiveThenAccepted) {
  auto a = Pressure(1);
  ASSERT_EQ(Send(*a, 0).verdict, ReferenceVerdict::kAccepted);
  auto b = Pressure(1, 2, 1, 6e5);
  ReferenceAction r = Send(*b, kSecond - 1, kOther);
  EXPECT_EQ(r.verdict, ReferenceVerdict::kBusy);
  ASSERT_TRUE(r.send_fault);
  EXPECT_EQ(r.fault.code, kFaultBusy);
  EXPECT_EQ(r.to, kOther);
  EXPECT_EQ(channel().accepted().values[0], 3e5);
  // The holder renews its lease ...
  auto a2 = Pressure(2);
  ASSERT_EQ(Send(*a2, kSecond / 2, kCommander).verdict, ReferenceVerdict::kAccepted);
  EXPECT_EQ(Send(*b, kSecond + 1, kOther).verdict, ReferenceVerdict::kBusy);
  // ... and once it lapses (1 s without a REFERENCE) the other takes over,
  // with its own seq baseline.
  r = Send(*b, kSecond / 2 + kSecond, kOther);
  EXPECT_EQ(r.verdict, ReferenceVerdict::kAccepted);
  EXPECT_EQ(channel().commander(), kOther);
  EXPECT_EQ(channel().accepted().values[0], 6e5);
  EXPECT_EQ(Send(*a2, kSecond / 2 + kSecond + 1, kCommander).verdict, ReferenceVerdict::kBusy);
  EXPECT_EQ(channel().counters().busy, 3u);
  EXPECT_EQ(channel().counters().commanders, 2u);
}

TEST_F(ReferenceChannelTest, AnInvalidReferenceDoesNotTakeTheChannel) {
  auto bad = Pressure(1, 2, 1, -5.0);
  EXPECT_EQ(Send(*bad, 0, kOther).verdict, ReferenceVerdict::kInvalid);
  EXPECT_FALSE(channel().has_commander());
  auto good = Pressure(1);
  EXPECT_EQ(Send(*good, 1, kCommander).verdict, ReferenceVerdict::kAccepted);
}

class ReferenceChannelAuthTest : public ReferenceChannelTest {
 protected:
  void SetUp() override {
    std::vector<std::uint8_t> secret(32, 0x33);
    key_ = MakeAuthKey(secret.data(), secret.size());
    settings_.key = &key_;
  }
  AuthKey key_;
};

TEST_F(ReferenceChannelAuthTest, WithAKeyOnlyTaggedReferencesCount) {
  auto m = Pressure(1);
  EXPECT_EQ(Send(*m).verdict, ReferenceVerdict::kAccepted);  // Send tags with the key
  const Bytes plain = Encode(*Pressure(2));
  ReferenceAction a = channel().Handle(plain.data(), plain.size(), kCommander, 0, run_);
  EXPECT_EQ(a.verdict, ReferenceVerdict::kDropped);
  EXPECT_FALSE(a.send_fault);  // never answered
  EXPECT_FALSE(a.send_ack);
  std::vector<std::uint8_t> other(32, 0x44);
  const AuthKey wrong = MakeAuthKey(other.data(), other.size());
  const Bytes forged = Encode(*Pressure(3), &wrong);
  a = channel().Handle(forged.data(), forged.size(), kCommander, 0, run_);
  EXPECT_EQ(a.verdict, ReferenceVerdict::kDropped);
  EXPECT_FALSE(a.send_fault);
  EXPECT_EQ(channel().counters().unauthenticated, 2u);
  EXPECT_EQ(channel().counters().accepted, 1u);
  // An authentic but invalid REFERENCE is answered (the commander is known).
  auto bad = Pressure(4);
  bad->mode = 9;
  a = Send(*bad);
  EXPECT_TRUE(a.send_fault);
}

TEST_F(ReferenceChannelAuthTest, WithAKeyMalformedIsNeverAnswered) {
  Bytes b = Encode(*Pressure(1), &key_);
  b[40] ^= 1;  // CRC breaks
  const ReferenceAction a = channel().Handle(b.data(), b.size(), kCommander, 0, run_);
  EXPECT_EQ(a.verdict, ReferenceVerdict::kDropped);
  EXPECT_FALSE(a.send_fault);
}

TEST(ReferenceChannelSettings, RefusesBadSettings) {
  EXPECT_THROW(ReferenceChannel(ReferenceChannelSettings{0}), std::invalid_argument);
  EXPECT_THROW(ReferenceChannel(ReferenceChannelSettings{65}), std::invalid_argument);
  ReferenceChannelSettings s{2};
  s.lease_ns = 0;
  EXPECT_THROW(ReferenceChannel{s}, std::invalid_argument);
}

}  // namespace
}  // namespace pneuma
