// Security of the control link: the bind rule (loopback unless --bind names
// another address), the FAULT rate limiter both ends use, and the rig's
// watchdog FAULT limit.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "pneuma/hardware/protocol/rate_limiter.h"
#include "pneuma/hardware/protocol/udp.h"

namespace pneuma {
namespace {

std::string Error(std::string_view url, std::string_view bind) {
  try {
    ResolveBindAddress(url, bind);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(BindRule, LoopbackIsTheDefault) {
  EXPECT_EQ(ResolveBindAddress("udp://127.0.0.1:47001", ""), (PeerAddress{kLoopbackIp, 47001}));
  EXPECT_EQ(ResolveBindAddress("udp://:47001", ""), (PeerAddress{kLoopbackIp, 47001}));
  EXPECT_EQ(ResolveBindAddress("udp://localhost:0", ""), (PeerAddress{kLoopbackIp, 0}));
  EXPECT_EQ(ResolveBindAddress("udp://127.0.0.2:5", ""), (PeerAddress{0x7F000002u, 5}));  // all of 127/8
}

TEST(BindRule, AnyOtherAddressNeedsBindToNameIt) {
  const std::string e = Error("udp://0.0.0.0:47001", "");
  EXPECT_NE(e.find("--listen udp://0.0.0.0:47001 is not a loopback address"), std::string::npos) << e;
  EXPECT_NE(e.find("--bind 0.0.0.0"), std::string::npos) << e;
  EXPECT_NE(Error("udp://192.168.1.5:47001", ""), "");
  EXPECT_EQ(ResolveBindAddress("udp://0.0.0.0:47001", "0.0.0.0"), (PeerAddress{0, 47001}));
  EXPECT_EQ(ResolveBindAddress("udp://:47001", "192.168.1.5"), (PeerAddress{0xC0A80105u, 47001}));
  EXPECT_EQ(ResolveBindAddress("udp://:47001", "localhost"), (PeerAddress{kLoopbackIp, 47001}));
}

TEST(BindRule, ContradictionsAndBadHostsAreRefused) {
  const std::string e = Error("udp://127.0.0.1:47001", "0.0.0.0");
  EXPECT_NE(e.find("name different addresses"), std::string::npos) << e;
  EXPECT_NE(e.find("udp://:47001"), std::string::npos) << e;
  EXPECT_NE(Error("udp://:1", "not-an-ip").find("--bind 'not-an-ip': expected a dotted IPv4"), std::string::npos);
  EXPECT_NE(Error("udp://:1", "udp://0.0.0.0:1"), "");
  EXPECT_NE(Error("http://127.0.0.1:1", ""), "");
}

TEST(BindRule, FlagNamesAreTheCallers) {
  try {
    ResolveBindAddress("udp://10.0.0.1:1", "", "--controller-bind", "--iface");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--controller-bind"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("--iface 10.0.0.1"), std::string::npos);
  }
}

TEST(RateLimiter, OnePerIntervalAndSuppressedAreCounted) {
  RateLimiter limit(1000);
  EXPECT_TRUE(limit.Ready(0));
  EXPECT_TRUE(limit.Allow(0));
  EXPECT_FALSE(limit.Ready(999));
  for (int t = 1; t < 1000; t += 100) EXPECT_FALSE(limit.Allow(t));
  EXPECT_TRUE(limit.Allow(1000));
  EXPECT_FALSE(limit.Allow(1500));
  EXPECT_EQ(limit.allowed(), 2u);
  EXPECT_EQ(limit.suppressed(), 11u);
  // A clock that steps backwards re-arms the limit instead of silencing it.
  EXPECT_TRUE(limit.Allow(10));
  RateLimiter off(0);
  EXPECT_TRUE(off.Allow(5));
  EXPECT_TRUE(off.Allow(5));
}

}  // namespace
}  // namespace pneuma

namespace pneuma {
namespace {

TEST(BindRule, ANonLoopbackBindWithoutAKeyWarnsNamingTheRisk) {
  const PeerAddress any{0, 41000}, lan{0xC0A80105u, 41000}, local{kLoopbackIp, 41000};
  const std::string w = UnauthenticatedBindWarning("mpc", any, false);
  EXPECT_NE(w.find("mpc: warning: bound to udp://0.0.0.0:41000"), std::string::npos) << w;
  EXPECT_NE(w.find("without --key-file"), std::string::npos) << w;
  EXPECT_NE(w.find("forge"), std::string::npos) << w;
  EXPECT_FALSE(UnauthenticatedBindWarning("rig", lan, false).empty());
  EXPECT_TRUE(UnauthenticatedBindWarning("mpc", any, true).empty());
  EXPECT_TRUE(UnauthenticatedBindWarning("mpc", local, false).empty());
}

}  // namespace
}  // namespace pneuma
