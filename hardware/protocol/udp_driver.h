#pragma once
// The driver interface over the wire protocol: the controller-side view of a
// driver (real rig or `pneuma rig`) on UDP. ReadState drains the socket
// (answering HELLOs and counting drops through the ProtocolSession) and keeps
// the newest STATE; WriteCommands answers it with one COMMAND. Non-blocking,
// no allocation after construction.
#include <cstdint>

#include "pneuma/hardware/protocol/driver.h"
#include "pneuma/hardware/protocol/protocol_session.h"
#include "pneuma/hardware/protocol/udp.h"

namespace pneuma {

class UdpDriver final : public Driver {
 public:
  /// Binds `listen` (udp://127.0.0.1:PORT); throws on a bad address or bind failure.
  UdpDriver(const std::string& listen, int n_act, double rate_hz);

  int n_act() const override { return session_.settings().n_act; }
  double rate_hz() const override;
  bool ReadState(StateSnapshot& out) override;
  void WriteCommands(const double* u, int n) override;
  std::int64_t NowNs() const override;
  /// True while a run is open and a STATE arrived within the last second.
  bool Healthy() const override;

  int local_port() const { return socket_.local_port(); }
  const ProtocolSession& session() const { return session_; }

 private:
  void Drain();
  UdpSocket socket_;
  ProtocolSession session_;
  std::uint8_t in_[kMaxDatagramSize], out_[kMaxDatagramSize];
  Header answer_{MessageType::kCommand};  // header of the newest STATE's COMMAND
  PeerAddress peer_{};
  bool have_state_ = false;
  std::int64_t last_state_ns_ = 0;
};

}  // namespace pneuma
