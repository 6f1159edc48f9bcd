#include "pneuma/hardware/protocol/udp_driver.h"

#include <chrono>
#include <cmath>

namespace pneuma {

UdpDriver::UdpDriver(const std::string& listen, int n_act, double rate_hz)
    : socket_(ParseUdpUrl(listen)), session_(SessionSettings{n_act, rate_hz}) {}

double UdpDriver::rate_hz() const {
  return session_.peer_rate_hz() > 0 ? session_.peer_rate_hz() : session_.settings().rate_hz;
}

std::int64_t UdpDriver::NowNs() const {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void UdpDriver::Drain() {
  for (;;) {
    const UdpRecvResult r = socket_.RecvFrom(in_, sizeof in_, 0);
    if (r.status != UdpStatus::kOk) return;
    const SessionAction a = session_.Handle(in_, r.size, r.from, NowNs());
    if (a.reply == SessionReply::kHello) {
      const size_t len = EncodeHello(a.hello, out_, sizeof out_);
      if (len) socket_.SendTo(out_, len, a.to);
    } else if (a.reply == SessionReply::kCommand && a.state_advanced) {
      answer_ = a.command_header;
      peer_ = a.to;
      have_state_ = true;
      last_state_ns_ = NowNs();
    }
    if (a.send_fault) {
      const size_t len = EncodeFault(a.fault, out_, sizeof out_);
      if (len) socket_.SendTo(out_, len, a.to);
    }
  }
}

bool UdpDriver::ReadState(StateSnapshot& out) {
  Drain();
  if (!have_state_) return false;
  out = session_.latest_state();
  return true;
}

void UdpDriver::WriteCommands(const double* u, int n) {
  if (!have_state_ || n != n_act()) return;
  CommandMessage cmd;
  cmd.header = answer_;
  for (int a = 0; a < n; ++a) {
    if (!std::isfinite(u[a])) return;  // never send a command the driver must drop
    cmd.u[a] = u[a];
  }
  const size_t len = EncodeCommand(cmd, out_, sizeof out_);
  if (len) socket_.SendTo(out_, len, peer_);
}

bool UdpDriver::Healthy() const {
  return session_.in_run() && have_state_ && NowNs() - last_state_ns_ < 1000000000LL;
}

}  // namespace pneuma
