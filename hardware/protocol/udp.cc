#include "pneuma/hardware/protocol/udp.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <stdexcept>

namespace pneuma {
namespace {

constexpr std::string_view kScheme = "udp://";

sockaddr_in ToSockaddr(PeerAddress a) {
  sockaddr_in sa;
  std::memset(&sa, 0, sizeof sa);
  sa.sin_family = AF_INET;
  sa.sin_addr.s_addr = htonl(a.ip);
  sa.sin_port = htons(a.port);
  return sa;
}

PeerAddress FromSockaddr(const sockaddr_in& sa) {
  return PeerAddress{ntohl(sa.sin_addr.s_addr), ntohs(sa.sin_port)};
}

std::int64_t MonotonicUs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

// Waits until fd is readable or timeout_us passes (negative: forever).
// Returns poll's result: > 0 readable, 0 timeout, < 0 error (errno set).
int WaitReadable(int fd, std::int64_t timeout_us) {
  pollfd pfd{fd, POLLIN, 0};
#if defined(__linux__)
  // ppoll keeps microsecond resolution; plain poll would round to ms.
  timespec ts{static_cast<time_t>(timeout_us / 1000000),
              static_cast<long>((timeout_us % 1000000) * 1000)};
  return ppoll(&pfd, 1, timeout_us < 0 ? nullptr : &ts, nullptr);
#else
  // Round up so a short timeout still waits rather than spinning.
  const int ms = timeout_us < 0 ? -1 : static_cast<int>((timeout_us + 999) / 1000);
  return poll(&pfd, 1, ms);
#endif
}

}  // namespace

PeerAddress ParseUdpUrl(std::string_view url) {
  const std::string quoted = "'" + std::string(url) + "'";
  if (url.substr(0, kScheme.size()) != kScheme)
    throw std::invalid_argument("UDP address " + quoted + " must start with udp://");
  const std::string_view rest = url.substr(kScheme.size());
  const std::size_t colon = rest.rfind(':');
  if (colon == std::string_view::npos)
    throw std::invalid_argument("UDP address " + quoted + " has no :PORT");
  const std::string_view host = rest.substr(0, colon);
  const std::string_view port = rest.substr(colon + 1);

  if (port.empty() || port.size() > 5)
    throw std::invalid_argument("UDP address " + quoted + ": port must be 0..65535");
  std::uint32_t port_value = 0;
  for (char c : port) {
    if (c < '0' || c > '9')
      throw std::invalid_argument("UDP address " + quoted + ": port must be 0..65535");
    port_value = port_value * 10 + static_cast<std::uint32_t>(c - '0');
  }
  if (port_value > 65535)
    throw std::invalid_argument("UDP address " + quoted + ": port must be 0..65535");

  PeerAddress address{kLoopbackIp, static_cast<std::uint16_t>(port_value)};
  if (host.empty() || host == "localhost") return address;
  // inet_pton accepts only strict dotted quads (no hostnames, no shorthand
  // like "127.1"), so nothing here resolves names or blocks.
  in_addr parsed;
  if (inet_pton(AF_INET, std::string(host).c_str(), &parsed) != 1)
    throw std::invalid_argument("UDP address " + quoted +
                                ": host must be a dotted IPv4 address or localhost");
  address.ip = ntohl(parsed.s_addr);
  return address;
}

PeerAddress ResolveBindAddress(std::string_view url, std::string_view bind_host,
                               std::string_view url_flag, std::string_view bind_flag) {
  const PeerAddress parsed = ParseUdpUrl(url);  // validates; throws naming the problem
  const std::string_view rest = url.substr(kScheme.size());
  const std::string_view host = rest.substr(0, rest.rfind(':'));
  const std::string u(url), uf(url_flag), bf(bind_flag);
  if (bind_host.empty()) {
    if (IsLoopback(parsed.ip)) return parsed;
    throw std::invalid_argument(uf + " " + u + " is not a loopback address; this end binds 127.0.0.1 unless " + bf +
                                " names another address explicitly (add " + bf + " " + std::string(host) +
                                " to listen there)");
  }
  PeerAddress bind;
  try {
    bind = ParseUdpUrl("udp://" + std::string(bind_host) + ":0");
  } catch (const std::invalid_argument&) {
    throw std::invalid_argument(bf + " '" + std::string(bind_host) +
                                "': expected a dotted IPv4 address (e.g. 0.0.0.0 or 192.168.1.5) or localhost");
  }
  if (!host.empty() && parsed.ip != bind.ip)
    throw std::invalid_argument(uf + " " + u + " and " + bf + " " + std::string(bind_host) +
                                " name different addresses; give the host once (e.g. " + uf + " udp://:" +
                                std::to_string(parsed.port) + " " + bf + " " + std::string(bind_host) + ")");
  return PeerAddress{bind.ip, parsed.port};
}

std::string UnauthenticatedBindWarning(std::string_view who, PeerAddress bound, bool has_key) {
  if (has_key || IsLoopback(bound.ip)) return "";
  return std::string(who) + ": warning: bound to " + FormatUdpUrl(bound) +
         " (reachable from other machines) without --key-file: anyone who can reach this port can forge STATEs, "
         "COMMANDs or FAULTs, drive the valves or vent the rig; give both ends the same --key-file "
         "(docs/link-security.md)";
}

std::string FormatUdpUrl(PeerAddress a) {
  char text[32];
  std::snprintf(text, sizeof text, "udp://%u.%u.%u.%u:%u", (a.ip >> 24) & 0xFFu,
                (a.ip >> 16) & 0xFFu, (a.ip >> 8) & 0xFFu, a.ip & 0xFFu,
                static_cast<unsigned>(a.port));
  return text;
}

const char* UdpStatusName(UdpStatus status) {
  switch (status) {
    case UdpStatus::kOk: return "ok";
    case UdpStatus::kTimeout: return "timeout";
    case UdpStatus::kWouldBlock: return "would_block";
    case UdpStatus::kTruncated: return "truncated";
    case UdpStatus::kError: return "error";
  }
  return "unknown";
}

UdpSocket::UdpSocket(std::string_view url) : UdpSocket(ParseUdpUrl(url)) {}

UdpSocket::UdpSocket(PeerAddress address) {
  auto fail = [&](const char* what) {
    const int err = errno;
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(std::string("UdpSocket: ") + what + " " + FormatUdpUrl(address) +
                             ": " + std::strerror(err));
  };
  fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd_ < 0) fail("cannot create a socket for");
  // Non-blocking so a spurious readiness report can never stall the loop;
  // close-on-exec so a spawned rig process does not inherit the port.
  const int fl = ::fcntl(fd_, F_GETFL, 0);
  if (fl < 0 || ::fcntl(fd_, F_SETFL, fl | O_NONBLOCK) < 0) fail("cannot make non-blocking");
  if (::fcntl(fd_, F_SETFD, FD_CLOEXEC) < 0) fail("cannot set close-on-exec on");
  const sockaddr_in sa = ToSockaddr(address);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&sa), sizeof sa) < 0) fail("cannot bind");
  sockaddr_in bound;
  socklen_t len = sizeof bound;
  if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &len) < 0)
    fail("cannot read the bound port of");
  local_ = FromSockaddr(bound);
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

UdpSocket::UdpSocket(UdpSocket&& other) noexcept : fd_(other.fd_), local_(other.local_) {
  other.fd_ = -1;
}

UdpSocket& UdpSocket::operator=(UdpSocket&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.fd_;
    local_ = other.local_;
    other.fd_ = -1;
  }
  return *this;
}

UdpStatus UdpSocket::SendTo(const std::uint8_t* data, std::size_t size, PeerAddress to,
                            int* error) {
  const sockaddr_in sa = ToSockaddr(to);
  for (;;) {
    const ssize_t n =
        ::sendto(fd_, data, size, 0, reinterpret_cast<const sockaddr*>(&sa), sizeof sa);
    if (n >= 0) return UdpStatus::kOk;  // UDP sends all or nothing
    if (errno == EINTR) continue;
    if (error) *error = errno;
    return (errno == EAGAIN || errno == EWOULDBLOCK) ? UdpStatus::kWouldBlock : UdpStatus::kError;
  }
}

UdpRecvResult UdpSocket::RecvFrom(std::uint8_t* buffer, std::size_t capacity,
                                  std::int64_t timeout_us) {
  UdpRecvResult result;
  const std::int64_t deadline = timeout_us > 0 ? MonotonicUs() + timeout_us : 0;
  for (;;) {
    // Try first: a datagram already queued costs one syscall, no poll.
    sockaddr_in src;
    iovec iov{buffer, capacity};
    msghdr msg;
    std::memset(&msg, 0, sizeof msg);
    msg.msg_name = &src;
    msg.msg_namelen = sizeof src;
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    const ssize_t n = ::recvmsg(fd_, &msg, 0);
    if (n >= 0) {
      result.from = FromSockaddr(src);
      // MSG_TRUNC: the kernel cut the datagram; a partial datagram is never
      // handed on as if it were whole.
      result.status = (msg.msg_flags & MSG_TRUNC) ? UdpStatus::kTruncated : UdpStatus::kOk;
      result.size = (msg.msg_flags & MSG_TRUNC) ? 0 : static_cast<std::size_t>(n);
      return result;
    }
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
      result.status = UdpStatus::kError;
      result.error = errno;
      return result;
    }
    if (errno == EINTR) continue;

    std::int64_t wait_us = timeout_us;  // negative: forever
    if (timeout_us == 0) {
      result.status = UdpStatus::kTimeout;
      return result;
    }
    if (timeout_us > 0) {
      wait_us = deadline - MonotonicUs();
      if (wait_us <= 0) {
        result.status = UdpStatus::kTimeout;
        return result;
      }
    }
    const int rc = WaitReadable(fd_, wait_us);
    if (rc < 0 && errno != EINTR) {
      result.status = UdpStatus::kError;
      result.error = errno;
      return result;
    }
    // Readable, interrupted or timed out: loop; the try-receive and the
    // deadline check above decide, so EINTR resumes with the time left.
  }
}

}  // namespace pneuma
