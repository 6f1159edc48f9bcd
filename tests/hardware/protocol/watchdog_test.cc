// Driver watchdog: trips after exactly three ticks without a valid COMMAND,
// reports once per trip, clears on the next valid COMMAND.
#include "pneuma/hardware/protocol/watchdog.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace pneuma {
namespace {

TEST(DriverWatchdog, TripsAfterExactlyThreeMissedTicks) {
  DriverWatchdog w;
  EXPECT_EQ(w.safe_value(), -1.0);
  WatchdogTick t = w.OnTick();
  EXPECT_FALSE(t.safe_mode);
  t = w.OnTick();
  EXPECT_FALSE(t.safe_mode);
  EXPECT_EQ(w.missed_ticks(), 2);
  t = w.OnTick();
  EXPECT_TRUE(t.safe_mode);
  EXPECT_TRUE(t.send_fault);
  EXPECT_EQ(w.trips(), 1u);
  // Still in safe mode, but the FAULT is sent once per trip.
  for (int i = 0; i < 100; ++i) {
    t = w.OnTick();
    EXPECT_TRUE(t.safe_mode);
    EXPECT_FALSE(t.send_fault);
  }
  EXPECT_EQ(w.trips(), 1u);
}

TEST(DriverWatchdog, ACommandInAnyTickResetsTheCount) {
  DriverWatchdog w;
  w.OnTick();
  w.OnTick();
  w.OnValidCommand();  // arrives in the third tick
  EXPECT_FALSE(w.OnTick().safe_mode);
  EXPECT_FALSE(w.OnTick().safe_mode);
  EXPECT_FALSE(w.OnTick().safe_mode);
  EXPECT_TRUE(w.OnTick().send_fault);  // three ticks after the command
}

TEST(DriverWatchdog, NextValidCommandEndsSafeModeAndReArms) {
  DriverWatchdog w;
  for (int i = 0; i < 3; ++i) w.OnTick();
  ASSERT_TRUE(w.safe_mode());
  EXPECT_TRUE(w.OnValidCommand());
  EXPECT_FALSE(w.safe_mode());
  EXPECT_FALSE(w.OnValidCommand());  // already out of safe mode
  EXPECT_FALSE(w.OnTick().safe_mode);  // the served tick
  EXPECT_FALSE(w.OnTick().safe_mode);
  EXPECT_FALSE(w.OnTick().safe_mode);
  const WatchdogTick t = w.OnTick();
  EXPECT_TRUE(t.safe_mode);
  EXPECT_TRUE(t.send_fault);  // a new trip reports again
  EXPECT_EQ(w.trips(), 2u);
}

TEST(DriverWatchdog, SettingsAreHonoured) {
  WatchdogSettings s;
  s.trip_ticks = 1;
  s.safe_value_v = -2.5;
  DriverWatchdog w(s);
  EXPECT_TRUE(w.OnTick().send_fault);
  EXPECT_EQ(w.safe_value(), -2.5);
  s.trip_ticks = 0;
  EXPECT_THROW(DriverWatchdog{s}, std::invalid_argument);
}

}  // namespace
}  // namespace pneuma
