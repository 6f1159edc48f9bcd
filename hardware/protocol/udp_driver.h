#pragma once
// The driver interface over the wire protocol: the controller-side view of a
// driver (real rig or `pneuma rig`) on UDP. ReadState drains the socket
// (answering HELLOs and counting drops through the ProtocolSession, so the
// run lease, plausibility and authentication rules hold) and keeps the
// newest STATE; WriteCommands answers it with one COMMAND; Shutdown sends
// the all-safe COMMAND and FAULT 6. Non-blocking, no allocation after
// construction.
#include <cstdint>
#include <string>

#include "pneuma/hardware/protocol/driver.h"
#include "pneuma/hardware/protocol/protocol_session.h"
#include "pneuma/hardware/protocol/udp.h"

namespace pneuma {

struct UdpDriverOptions {
  std::string listen = "udp://127.0.0.1:0";
  int n_act = 1;
  double rate_hz = 100.0;     ///< announced in HELLO replies [Hz]
  double tick_s = 0.0;        ///< the controller's tick (SessionSettings::tick_s); 0: any rate
  std::string key_file;       ///< authenticate the link with this key (empty: no key)
};

class UdpDriver final : public Driver {
 public:
  /// Binds options.listen; throws on a bad address, bind failure or key file.
  explicit UdpDriver(const UdpDriverOptions& options);
  /// Binds `listen` (udp://127.0.0.1:PORT), no key.
  UdpDriver(const std::string& listen, int n_act, double rate_hz);
  ~UdpDriver() override;

  int n_act() const override { return session_.settings().n_act; }
  double rate_hz() const override;
  bool ReadState(StateSnapshot& out) override;
  void WriteCommands(const double* u, int n) override;
  std::int64_t NowNs() const override;
  /// True while a run is open and a STATE arrived within the last second.
  bool Healthy() const override;

  /// Ends the run (spec "shutdown"): every valve at u_safe, then FAULT 6.
  /// Once only; the destructor calls it when it was not called.
  void Shutdown(double u_safe = -1.0);

  int local_port() const { return socket_.local_port(); }
  const ProtocolSession& session() const { return session_; }

 private:
  static SessionSettings Settings(const UdpDriverOptions& o, const AuthKey* key);
  void Drain();
  AuthKey key_;
  bool has_key_ = false;
  UdpSocket socket_;
  ProtocolSession session_;
  std::uint8_t in_[kMaxWireDatagramSize], out_[kMaxWireDatagramSize];
  Header answer_{MessageType::kCommand};  // header of the newest STATE's COMMAND
  PeerAddress peer_{};
  bool have_state_ = false;
  bool shut_down_ = false;
  std::int64_t last_state_ns_ = 0;
};

}  // namespace pneuma
