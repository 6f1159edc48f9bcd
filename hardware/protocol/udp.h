#pragma once
// A small POSIX UDP socket for the protocol loop: bind once (throws on the
// cold path), then send and receive into caller buffers with status codes,
// never exceptions and never allocation per datagram.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "pneuma/hardware/protocol/peer_address.h"

namespace pneuma {

/// Parses "udp://HOST:PORT". HOST is a dotted IPv4 address, "localhost", or
/// empty for 127.0.0.1; PORT is 0..65535 (0: an ephemeral port at bind).
/// Throws std::invalid_argument naming the problem.
PeerAddress ParseUdpUrl(std::string_view url);

/// "udp://A.B.C.D:PORT", the inverse of ParseUdpUrl (for logs and CLIs).
std::string FormatUdpUrl(PeerAddress address);

/// True for 127.0.0.0/8: reachable from this machine only.
constexpr bool IsLoopback(std::uint32_t ip) { return (ip >> 24) == 127u; }

/// The bind rule of the control link (README, "Security of the control
/// link"): an end binds loopback unless `bind_host` names another address
/// explicitly. `url` is "udp://HOST:PORT" (ParseUdpUrl); `bind_host` a dotted
/// IPv4 address, "localhost", or empty (not given).
///  - bind_host empty: HOST must be empty, "localhost" or in 127.0.0.0/8;
///    any other HOST (0.0.0.0 too) is refused.
///  - bind_host given: the result is bind_host:PORT; HOST must be empty or
///    the same address (a different one is a contradiction, refused).
/// Throws std::invalid_argument naming `url_flag` / `bind_flag` and the fix.
PeerAddress ResolveBindAddress(std::string_view url, std::string_view bind_host,
                               std::string_view url_flag = "--listen",
                               std::string_view bind_flag = "--bind");

/// The warning an end prints when it binds `bound` outside loopback without
/// --key-file (spec "Authentication (optional)"), naming the risk; "" when
/// bound is loopback or a key is used. `who` names the end ("mpc", "rig").
std::string UnauthenticatedBindWarning(std::string_view who, PeerAddress bound, bool has_key);

enum class UdpStatus : std::uint8_t {
  kOk,
  kTimeout,     ///< RecvFrom: nothing arrived in time
  kWouldBlock,  ///< SendTo: the socket buffer is full; the datagram was not sent
  kTruncated,   ///< RecvFrom: the datagram was larger than the buffer and is discarded
  kError,       ///< see error (errno)
};
const char* UdpStatusName(UdpStatus status);

struct UdpRecvResult {
  UdpStatus status = UdpStatus::kError;
  std::size_t size = 0;  ///< bytes received (kOk)
  PeerAddress from{};    ///< source (kOk, kTruncated)
  int error = 0;         ///< errno (kError)
};

/// A bound, non-blocking IPv4 UDP socket. Move-only; closes on destruction.
class UdpSocket {
 public:
  /// Binds to address (port 0: ephemeral). Throws std::runtime_error with
  /// the address and the system error.
  explicit UdpSocket(PeerAddress address);
  /// Binds to ParseUdpUrl(url).
  explicit UdpSocket(std::string_view url);
  ~UdpSocket();
  UdpSocket(UdpSocket&& other) noexcept;
  UdpSocket& operator=(UdpSocket&& other) noexcept;
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  /// The bound address, with the actual port when bound to port 0.
  PeerAddress local_address() const { return local_; }
  std::uint16_t local_port() const { return local_.port; }
  int fd() const { return fd_; }  ///< for callers multiplexing several sockets

  /// Sends one datagram; never blocks.
  UdpStatus SendTo(const std::uint8_t* data, std::size_t size, PeerAddress to, int* error = nullptr);

  /// Receives one datagram into buffer, waiting at most timeout_us [us]
  /// (0: poll once and return; negative: wait indefinitely). Signals do not
  /// cut the wait short.
  UdpRecvResult RecvFrom(std::uint8_t* buffer, std::size_t capacity, std::int64_t timeout_us);

 private:
  int fd_ = -1;
  PeerAddress local_{};
};

}  // namespace pneuma
