// The reply thread's real-time class (runners/mpc/realtime_priority.h).
#include <gtest/gtest.h>
#include <sched.h>

#include <string>
#include <thread>

#include "pneuma/common/realtime_priority.h"

namespace pneuma {
namespace {

TEST(RealtimePriority, ZeroKeepsTheThreadAsItIs) {
  std::thread t([] {
    const std::string before = ThreadSchedulingName();
    EXPECT_EQ(RaiseThreadToRealtime(0), "");
    EXPECT_EQ(ThreadSchedulingName(), before);
  });
  t.join();
}

TEST(RealtimePriority, OutOfRangeIsRefusedWithTheRange) {
  std::thread t([] {
    EXPECT_NE(RaiseThreadToRealtime(100).find("outside 1..99"), std::string::npos);
    EXPECT_NE(RaiseThreadToRealtime(-1).find("outside 1..99"), std::string::npos);
    EXPECT_EQ(ThreadSchedulingName(), "SCHED_OTHER");
  });
  t.join();
}

// Granted (root or CAP_SYS_NICE): the thread is SCHED_FIFO at that priority
// and a thread it starts afterwards is not (the planner keeps the normal
// class only when started before; std::thread inherits). Refused: a reason.
TEST(RealtimePriority, RaisedOrToldWhyNot) {
  std::thread t([] {
    const std::string why = RaiseThreadToRealtime(7);
    if (!why.empty()) {
      EXPECT_NE(why.find("SCHED_FIFO 7 refused"), std::string::npos) << why;
      EXPECT_EQ(ThreadSchedulingName(), "SCHED_OTHER");
      return;
    }
    EXPECT_EQ(ThreadSchedulingName(), "SCHED_FIFO 7");
    std::string child;
    std::thread c([&] { child = ThreadSchedulingName(); });
    c.join();
    EXPECT_EQ(child, "SCHED_FIFO 7") << "threads inherit the class: start the planner before raising the reply thread";
  });
  t.join();
}

}  // namespace
}  // namespace pneuma
