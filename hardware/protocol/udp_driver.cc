#include "pneuma/hardware/protocol/udp_driver.h"

#include <chrono>
#include <cmath>

#include "pneuma/hardware/protocol/key_file.h"

namespace pneuma {
namespace {

UdpDriverOptions Plain(const std::string& listen, int n_act, double rate_hz) {
  UdpDriverOptions o;
  o.listen = listen;
  o.n_act = n_act;
  o.rate_hz = rate_hz;
  return o;
}

}  // namespace

SessionSettings UdpDriver::Settings(const UdpDriverOptions& o, const AuthKey* key) {
  SessionSettings s;
  s.n_act = o.n_act;
  s.rate_hz = o.rate_hz;
  s.tick_s = o.tick_s;
  s.key = key;
  return s;
}

UdpDriver::UdpDriver(const UdpDriverOptions& o)
    : key_(o.key_file.empty() ? AuthKey{} : LoadKeyFile(o.key_file)),
      has_key_(!o.key_file.empty()),
      socket_(ParseUdpUrl(o.listen)),
      session_(Settings(o, has_key_ ? &key_ : nullptr)) {}

UdpDriver::UdpDriver(const std::string& listen, int n_act, double rate_hz)
    : UdpDriver(Plain(listen, n_act, rate_hz)) {}

UdpDriver::~UdpDriver() { Shutdown(); }

double UdpDriver::rate_hz() const {
  return session_.peer_rate_hz() > 0 ? session_.peer_rate_hz() : session_.settings().rate_hz;
}

std::int64_t UdpDriver::NowNs() const {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void UdpDriver::Drain() {
  const AuthKey* key = has_key_ ? &key_ : nullptr;
  for (;;) {
    const UdpRecvResult r = socket_.RecvFrom(in_, sizeof in_, 0);
    if (r.status != UdpStatus::kOk) return;
    const SessionAction a = session_.Handle(in_, r.size, r.from, NowNs());
    if (a.new_run) have_state_ = false;  // the old run's STATE must not be answered into the new one
    if (a.reply == SessionReply::kHello) {
      const size_t len = EncodeHello(a.hello, out_, sizeof out_, key);
      if (len) socket_.SendTo(out_, len, a.to);
    } else if (a.reply == SessionReply::kCommand && a.state_advanced) {
      answer_ = a.command_header;
      peer_ = a.to;
      have_state_ = true;
      last_state_ns_ = NowNs();
    }
    if (a.send_fault) {
      const size_t len = EncodeFault(a.fault, out_, sizeof out_, key);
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
  if (!have_state_ || n != n_act() || shut_down_) return;
  CommandMessage cmd;
  cmd.header = answer_;
  for (int a = 0; a < n; ++a) {
    if (!std::isfinite(u[a])) return;  // never send a command the driver must drop
    cmd.u[a] = u[a];
  }
  const size_t len = EncodeCommand(cmd, out_, sizeof out_, has_key_ ? &key_ : nullptr);
  if (len) socket_.SendTo(out_, len, peer_);
}

void UdpDriver::Shutdown(double u_safe) {
  if (shut_down_) return;
  shut_down_ = true;
  if (!session_.in_run()) return;
  const AuthKey* key = has_key_ ? &key_ : nullptr;
  CommandMessage cmd;
  cmd.header = session_.ShutdownCommandHeader();
  for (int a = 0; a < n_act(); ++a) cmd.u[a] = u_safe;
  size_t len = EncodeCommand(cmd, out_, sizeof out_, key);
  if (len) socket_.SendTo(out_, len, session_.peer());
  len = EncodeFault(session_.ShutdownFault("shutdown: the controller stopped"), out_, sizeof out_, key);
  if (len) socket_.SendTo(out_, len, session_.peer());
}

bool UdpDriver::Healthy() const {
  return session_.in_run() && have_state_ && NowNs() - last_state_ns_ < 1000000000LL;
}

}  // namespace pneuma
