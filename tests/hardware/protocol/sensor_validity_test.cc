// The one bad-sensor rule (hardware/protocol/sensor_validity.h): the session
// vents exactly the actuators BadSensorMask names, for random corruptions of
// every field, so the UDP path (the session) and the in-process plant path
// (runners/control/rig_plant.cc, which calls BadSensorMask directly) agree.
#include "pneuma/hardware/protocol/sensor_validity.h"

#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <vector>

#include "pneuma/hardware/protocol/protocol_session.h"

namespace pneuma {
namespace {

using Bytes = std::vector<std::uint8_t>;
constexpr int kNAct = 5;
constexpr PeerAddress kDriver{kLoopbackIp, 40000};

StateMessage GoodState(std::uint32_t seq) {
  StateMessage m;
  m.header.seq = seq;
  m.header.n_act = kNAct;
  m.p_c = 6e5;
  m.p_r = 1e5;
  for (int i = 0; i < kNAct; ++i) {
    m.p[i] = 2e5;
    m.v[i] = 1e-5;
    m.v_dot[i] = 0.0;
    m.valid[i] = true;
  }
  return m;
}

TEST(SensorValidity, TheRuleOnEachField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  StateMessage s = GoodState(1);
  EXPECT_EQ(BadSensorMask(s, kNAct), 0u);
  s.p[1] = 0;
  s.v[3] = -1e-6;
  EXPECT_EQ(BadSensorMask(s, kNAct), 0b01010u);
  s = GoodState(1);
  s.v_dot[4] = nan;
  s.valid[0] = false;
  EXPECT_EQ(BadSensorMask(s, kNAct), 0b10001u);
  s.v_dot[4] = -3.0;  // any finite rate is fine
  EXPECT_EQ(BadSensorMask(s, kNAct), 0b00001u);
  bool supply_bad = false;
  s.p_r = nan;
  EXPECT_EQ(BadSensorMask(s, kNAct, &supply_bad), 0b11111u);
  EXPECT_TRUE(supply_bad);
  EXPECT_EQ(BadSensorMask(s, 64), ~std::uint64_t{0});
}

TEST(SensorValidity, TheSessionVentsWhatTheRuleNames) {
  SessionSettings settings;
  settings.n_act = kNAct;
  settings.rate_hz = 100.0;
  ProtocolSession session(settings);
  std::int64_t now_ns = 0;
  const auto send = [&](const Bytes& b) {
    now_ns += 1000;
    return session.Handle(b.data(), b.size(), kDriver, now_ns);
  };
  HelloMessage hello;
  hello.header.seq = 1;
  hello.header.n_act = kNAct;
  hello.rate_hz = 100.0;
  Bytes b(kMaxDatagramSize);
  b.resize(EncodeHello(hello, b.data(), b.size()));
  send(b);

  const double kBad[] = {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                         std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  std::mt19937 rng(12);
  std::uniform_int_distribution<int> field(0, 12), which(0, 4), act(0, kNAct - 1);
  int vented = 0;
  for (std::uint32_t seq = 1; seq <= 400; ++seq) {
    StateMessage s = GoodState(seq);
    s.header.t_ns = seq * 10000000ull;
    for (int k = 0; k < 2; ++k) {
      const int a = act(rng);
      const double bad = kBad[which(rng)];
      switch (field(rng)) {
        case 0: s.valid[a] = false; break;
        case 1: case 2: s.p[a] = bad; break;
        case 3: case 4: s.v[a] = bad; break;
        case 5: s.v_dot[a] = bad; break;  // 0 and -1 are valid rates
        case 6: s.p_c = bad; break;
        case 7: s.p_r = bad; break;
        default: break;  // left good
      }
    }
    b.assign(kMaxDatagramSize, 0);
    b.resize(EncodeState(s, b.data(), b.size()));
    const SessionAction action = send(b);
    ASSERT_EQ(action.reply, SessionReply::kCommand) << seq;
    EXPECT_EQ(action.safe_mask, BadSensorMask(s, kNAct)) << seq;
    vented += action.safe_mask != 0;
  }
  EXPECT_GT(vented, 100);  // the corruptions were seen, not all filtered out
  EXPECT_LT(vented, 400);
}

}  // namespace
}  // namespace pneuma
