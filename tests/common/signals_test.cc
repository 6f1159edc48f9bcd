// The one SIGINT / SIGTERM helper (common/signals.h): a signal is recorded,
// not fatal, while a StopSignals lives; the previous handlers come back.
#include "pneuma/common/signals.h"

#include <gtest/gtest.h>

#include <csignal>

namespace pneuma {
namespace {

void (*HandlerOf(int sig))(int) {
  struct sigaction now {};
  sigaction(sig, nullptr, &now);
  return now.sa_handler;
}

TEST(StopSignals, RecordsTheSignalAndRestoresTheHandlers) {
  const auto before_int = HandlerOf(SIGINT), before_term = HandlerOf(SIGTERM);
  {
    const StopSignals signals;
    EXPECT_EQ(StopSignals::received(), 0);
    EXPECT_FALSE(StopSignals::flag()->load());
    ASSERT_EQ(std::raise(SIGTERM), 0);  // would end the test process without the handler
    EXPECT_EQ(StopSignals::received(), SIGTERM);
    EXPECT_TRUE(StopSignals::flag()->load());
    ASSERT_EQ(std::raise(SIGINT), 0);
    EXPECT_EQ(StopSignals::received(), SIGINT);
    struct sigaction now {};
    sigaction(SIGTERM, nullptr, &now);
    EXPECT_EQ(now.sa_flags & SA_RESTART, 0) << "blocking calls must return early";
  }
  EXPECT_EQ(HandlerOf(SIGINT), before_int);
  EXPECT_EQ(HandlerOf(SIGTERM), before_term);
  // A new run starts clean.
  const StopSignals again;
  EXPECT_EQ(StopSignals::received(), 0);
  EXPECT_FALSE(StopSignals::flag()->load());
}

TEST(StopSignals, NotInstalledLeavesTheHandlersAlone) {
  const auto before = HandlerOf(SIGTERM);
  const StopSignals none(false);
  EXPECT_EQ(HandlerOf(SIGTERM), before);
}

}  // namespace
}  // namespace pneuma
