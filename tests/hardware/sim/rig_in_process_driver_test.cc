// The lockstep in-process driver: the Driver interface over the plant, the
// driver-side watchdog, and a deterministic closed loop without sockets.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "pneuma/hardware/protocol/driver.h"
#include "pneuma/hardware/sim/in_process_driver.h"

namespace pneuma {
namespace {

RigConfig Chambers(int n) {
  RigConfig c;
  c.mode = RigMode::kChamber;
  c.n_act = n;
  c.WithoutNoise();
  return c;
}

TEST(RigInProcessDriver, StatesAdvanceOneTickPerCommand) {
  InProcessDriver d(Chambers(2));
  Driver& driver = d;
  StateSnapshot s;
  ASSERT_TRUE(driver.ReadState(s));
  EXPECT_EQ(s.header.seq, 0u);
  EXPECT_EQ(s.header.t_ns, 0u);
  EXPECT_EQ(s.header.n_act, 2);
  EXPECT_EQ(driver.n_act(), 2);
  EXPECT_EQ(driver.rate_hz(), 200.0);
  const double u[2] = {0.5, -0.5};
  for (int k = 1; k <= 5; ++k) {
    driver.WriteCommands(u, 2);
    ASSERT_TRUE(driver.ReadState(s));
    EXPECT_EQ(s.header.seq, static_cast<std::uint32_t>(k));
    EXPECT_EQ(s.header.t_ns, static_cast<std::uint64_t>(k) * 5000000u);
    EXPECT_EQ(driver.NowNs(), k * 5000000LL);
    EXPECT_EQ(s.header.flags, 0);
  }
  EXPECT_TRUE(driver.Healthy());
  EXPECT_GT(s.p[0], s.p[1]);
  EXPECT_EQ(d.applied()[0], 0.5);
}

TEST(RigInProcessDriver, WatchdogVentsAfterThreeMissedTicks) {
  InProcessDriver d(Chambers(2));
  const double u[2] = {1.0, 1.0};
  for (int k = 0; k < 40; ++k) d.WriteCommands(u, 2);
  StateSnapshot s;
  d.ReadState(s);
  const double p_filled = s.p[0];
  EXPECT_GT(p_filled, 550e3);

  d.SkipTick();
  d.SkipTick();
  d.ReadState(s);
  EXPECT_FALSE(d.safe_mode());
  EXPECT_EQ(s.header.flags & kStateFlagSafeMode, 0);
  EXPECT_EQ(d.applied()[0], 1.0);  // the last valid command is held
  EXPECT_EQ(d.watchdog_faults(), 0u);

  d.SkipTick();  // the third: trip
  d.ReadState(s);
  EXPECT_TRUE(d.safe_mode());
  EXPECT_NE(s.header.flags & kStateFlagSafeMode, 0);
  EXPECT_EQ(d.applied()[0], -1.0);
  EXPECT_EQ(d.applied()[1], -1.0);
  EXPECT_EQ(d.watchdog_faults(), 1u);

  for (int k = 0; k < 60; ++k) d.SkipTick();
  d.ReadState(s);
  EXPECT_LT(s.p[0], 200e3);  // vented
  EXPECT_EQ(d.watchdog_faults(), 1u);  // once per trip
  EXPECT_EQ(d.missed_ticks(), 63u);

  // An invalid command (wrong count, non-finite) does not end safe mode.
  const double bad[2] = {0.0, std::numeric_limits<double>::quiet_NaN()};
  d.WriteCommands(bad, 2);
  d.WriteCommands(u, 1);
  EXPECT_TRUE(d.safe_mode());
  EXPECT_EQ(d.invalid_commands(), 2u);

  // The next valid command ends it.
  d.WriteCommands(u, 2);
  d.ReadState(s);
  EXPECT_FALSE(d.safe_mode());
  EXPECT_EQ(s.header.flags & kStateFlagSafeMode, 0);
  EXPECT_EQ(d.applied()[0], 1.0);
  // And a second trip reports again.
  for (int k = 0; k < 3; ++k) d.SkipTick();
  EXPECT_EQ(d.watchdog_faults(), 2u);
}

TEST(RigInProcessDriver, CommandsAreClampedToTheValveRange) {
  InProcessDriver d(Chambers(1));
  const double u = 12.0;
  d.WriteCommands(&u, 1);
  EXPECT_EQ(d.applied()[0], 5.0);
  const double v = -7.0;
  d.WriteCommands(&v, 1);
  EXPECT_EQ(d.applied()[0], -5.0);
}

// A PI pressure loop written against Driver only.
std::vector<double> ClosedLoop(Driver& driver, double target, int ticks) {
  std::vector<double> trace;
  std::vector<double> u(driver.n_act()), z(driver.n_act(), 0.0);
  const double dt = 1.0 / driver.rate_hz();
  StateSnapshot s;
  for (int k = 0; k < ticks; ++k) {
    driver.ReadState(s);
    for (int i = 0; i < driver.n_act(); ++i) {
      const double e = target - s.p[i];  // [Pa]
      z[i] = std::clamp(z[i] + 1e-5 * e * dt, -0.3, 0.3);
      u[i] = std::clamp(1e-6 * e + z[i], -0.3, 0.3);
    }
    driver.WriteCommands(u.data(), driver.n_act());
    trace.push_back(s.p[0]);
  }
  return trace;
}

TEST(RigInProcessDriver, ClosedLoopIsDeterministicAndTracks) {
  RigConfig c;
  c.mode = RigMode::kChamber;
  c.n_act = 4;  // noise on: spool, pressure sensor
  InProcessDriver a(c), b(c);
  const auto ta = ClosedLoop(a, 300e3, 400);
  const auto tb = ClosedLoop(b, 300e3, 400);
  EXPECT_EQ(ta, tb);
  double mean = 0;
  for (int k = 300; k < 400; ++k) mean += ta[k] / 100;
  EXPECT_NEAR(mean, 300e3, 10e3);
  c.seed = 99;
  InProcessDriver other(c);
  EXPECT_NE(ClosedLoop(other, 300e3, 400), ta);
}

TEST(RigInProcessDriver, HandModeReportsVolumesFromTheJoint) {
  RigConfig c;
  c.n_act = 2;
  c.WithoutNoise();
  InProcessDriver d(c);
  const double u[2] = {1.0, -1.0};
  for (int k = 0; k < 60; ++k) d.WriteCommands(u, 2);
  StateSnapshot s;
  d.ReadState(s);
  EXPECT_GT(d.plant().joint_angle(0), 0.1);
  EXPECT_GT(s.v[0], s.v[1]);
  EXPECT_NEAR(s.v[0] + s.v[1], 2 * (c.joint.v_dead + c.TubeVolumeM3() + c.joint.area * c.joint.l_mid), 1e-10);
}

}  // namespace
}  // namespace pneuma
