#pragma once
// The source or destination of a datagram, as plain data so the protocol
// logic can compare peers without touching sockets.
#include <cstdint>

namespace pneuma {

/// An IPv4 UDP endpoint. Both fields in host byte order (127.0.0.1 is
/// ip = 0x7F000001).
struct PeerAddress {
  std::uint32_t ip = 0;
  std::uint16_t port = 0;
};

inline bool operator==(const PeerAddress& a, const PeerAddress& b) {
  return a.ip == b.ip && a.port == b.port;
}
inline bool operator!=(const PeerAddress& a, const PeerAddress& b) { return !(a == b); }

/// 127.0.0.1, the default bind address of both ends.
inline constexpr std::uint32_t kLoopbackIp = 0x7F000001u;

}  // namespace pneuma
