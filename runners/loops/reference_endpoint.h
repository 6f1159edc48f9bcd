#pragma once
// The controller's reference endpoint (docs/reference-channel.md): its own
// socket and thread, so a REFERENCE (up to 65 kB to check, tag and splice)
// never delays a STATE's reply. The reply thread publishes what the channel
// needs of the run in a RunClock; accepted targets go to a ReferenceStream.
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "pneuma/hardware/protocol/reference_channel.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/runners/control/streamed_reference.h"

namespace pneuma {

/// The run as the reply thread last saw it (written there, read here).
struct RunClock {
  std::atomic<bool> in_run{false};
  std::atomic<double> plant_time{0.0};  ///< [s]
  std::atomic<bool> has_state{false};
  std::atomic<double> p_c{0.0}, p_r{0.0};  ///< newest STATE's [Pa]
};

class ReferenceEndpoint {
 public:
  /// Binds `address` (throws std::runtime_error naming it). key: not owned.
  ReferenceEndpoint(PeerAddress address, int n_act, const AuthKey* key, ReferenceStream& stream,
                    const RunClock& clock);
  ~ReferenceEndpoint();
  std::uint16_t port() const { return socket_.local_port(); }
  void Start();
  void Stop();
  /// FAULT 6 to a live commander (the controller stops). After Stop.
  void SendShutdown(const char* reason);
  /// Read after Stop.
  const ReferenceCounters& counters() const { return channel_.counters(); }

 private:
  void Loop();
  void Handle(std::size_t size, PeerAddress from);
  void Send(std::size_t len, PeerAddress to);

  UdpSocket socket_;
  ReferenceChannel channel_;
  const AuthKey* key_;
  ReferenceStream& stream_;
  const RunClock& clock_;
  std::vector<std::uint8_t> in_, out_;  // sized once: the largest REFERENCE with a tag
  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace pneuma
