// UDP transport on loopback: URL parsing, ephemeral ports, send/receive with
// the peer address, receive timeouts and truncation.
#include "pneuma/hardware/protocol/udp.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <stdexcept>

namespace pneuma {
namespace {

TEST(UdpUrl, ParsesValidAddresses) {
  PeerAddress a = ParseUdpUrl("udp://127.0.0.1:5000");
  EXPECT_EQ(a.ip, kLoopbackIp);
  EXPECT_EQ(a.port, 5000);
  a = ParseUdpUrl("udp://:0");
  EXPECT_EQ(a.ip, kLoopbackIp);
  EXPECT_EQ(a.port, 0);
  a = ParseUdpUrl("udp://localhost:65535");
  EXPECT_EQ(a.ip, kLoopbackIp);
  EXPECT_EQ(a.port, 65535);
  a = ParseUdpUrl("udp://10.1.2.3:7");
  EXPECT_EQ(a.ip, 0x0A010203u);
  EXPECT_EQ(FormatUdpUrl(a), "udp://10.1.2.3:7");
  EXPECT_EQ(ParseUdpUrl(FormatUdpUrl(a)), a);
}

TEST(UdpUrl, RejectsInvalidAddresses) {
  for (const char* bad :
       {"", "127.0.0.1:5000", "tcp://127.0.0.1:5000", "udp://127.0.0.1", "udp://127.0.0.1:",
        "udp://127.0.0.1:65536", "udp://127.0.0.1:123456", "udp://127.0.0.1:-1",
        "udp://127.0.0.1:+5", "udp://127.0.0.1:5x", "udp://127.0.0.256:1", "udp://127.1:1",
        "udp://example.com:1", "udp://[::1]:1", "udp://127.0.0.1:1 "}) {
    EXPECT_THROW(ParseUdpUrl(bad), std::invalid_argument) << bad;
  }
}

TEST(UdpSocket, BindsEphemeralPortAndExposesIt) {
  UdpSocket s("udp://127.0.0.1:0");
  EXPECT_NE(s.local_port(), 0);
  EXPECT_EQ(s.local_address().ip, kLoopbackIp);
  // The port is taken: binding it again is a clear cold-path error.
  try {
    UdpSocket again(s.local_address());
    FAIL() << "second bind succeeded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot bind"), std::string::npos) << e.what();
  }
}

TEST(UdpSocket, LoopbackSendReceiveBothWays) {
  UdpSocket a(PeerAddress{kLoopbackIp, 0});
  UdpSocket b(PeerAddress{kLoopbackIp, 0});
  const std::uint8_t ping[] = {'p', 'i', 'n', 'g'};
  ASSERT_EQ(a.SendTo(ping, sizeof ping, b.local_address()), UdpStatus::kOk);
  std::uint8_t buf[64];
  UdpRecvResult r = b.RecvFrom(buf, sizeof buf, 1000000);
  ASSERT_EQ(r.status, UdpStatus::kOk) << UdpStatusName(r.status);
  ASSERT_EQ(r.size, sizeof ping);
  EXPECT_EQ(std::memcmp(buf, ping, sizeof ping), 0);
  EXPECT_EQ(r.from, a.local_address());
  // Reply to the source, as the protocol does.
  const std::uint8_t pong[] = {'p', 'o', 'n', 'g', '!'};
  ASSERT_EQ(b.SendTo(pong, sizeof pong, r.from), UdpStatus::kOk);
  r = a.RecvFrom(buf, sizeof buf, 1000000);
  ASSERT_EQ(r.status, UdpStatus::kOk);
  EXPECT_EQ(r.size, sizeof pong);
  EXPECT_EQ(r.from, b.local_address());
}

TEST(UdpSocket, ReceiveTimesOut) {
  UdpSocket s(PeerAddress{kLoopbackIp, 0});
  std::uint8_t buf[16];
  EXPECT_EQ(s.RecvFrom(buf, sizeof buf, 0).status, UdpStatus::kTimeout);
  const auto start = std::chrono::steady_clock::now();
  const UdpRecvResult r = s.RecvFrom(buf, sizeof buf, 20000);
  const double waited_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(r.status, UdpStatus::kTimeout);
  EXPECT_GE(waited_us, 19000.0);
  EXPECT_LT(waited_us, 1000000.0);
}

TEST(UdpSocket, OversizedDatagramIsReportedTruncated) {
  UdpSocket a(PeerAddress{kLoopbackIp, 0});
  UdpSocket b(PeerAddress{kLoopbackIp, 0});
  std::uint8_t big[100] = {};
  ASSERT_EQ(a.SendTo(big, sizeof big, b.local_address()), UdpStatus::kOk);
  std::uint8_t small[10];
  const UdpRecvResult r = b.RecvFrom(small, sizeof small, 1000000);
  EXPECT_EQ(r.status, UdpStatus::kTruncated);
  EXPECT_EQ(r.from, a.local_address());
  // The truncated datagram is consumed: the next receive times out.
  EXPECT_EQ(b.RecvFrom(small, sizeof small, 0).status, UdpStatus::kTimeout);
}

TEST(UdpSocket, MoveTransfersOwnership) {
  UdpSocket a(PeerAddress{kLoopbackIp, 0});
  const PeerAddress addr = a.local_address();
  UdpSocket b(std::move(a));
  EXPECT_EQ(a.fd(), -1);
  EXPECT_EQ(b.local_address(), addr);
  UdpSocket c(PeerAddress{kLoopbackIp, 0});
  c = std::move(b);
  EXPECT_EQ(c.local_address(), addr);
}

}  // namespace
}  // namespace pneuma
