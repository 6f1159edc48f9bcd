#include "pneuma/runners/loops/reference_endpoint.h"

#include "pneuma/common/clock.h"

namespace pneuma {

ReferenceEndpoint::ReferenceEndpoint(PeerAddress address, int n_act, const AuthKey* key, ReferenceStream& stream,
                                     const RunClock& clock)
    : socket_(address),
      channel_([&] {
        ReferenceChannelSettings s;
        s.n_act = n_act;
        s.key = key;
        return s;
      }()),
      key_(key),
      stream_(stream),
      clock_(clock),
      in_(kMaxReferenceWireSize),
      out_(kMaxWireDatagramSize) {}

ReferenceEndpoint::~ReferenceEndpoint() { Stop(); }

void ReferenceEndpoint::Start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] { Loop(); });
}

void ReferenceEndpoint::Stop() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
}

void ReferenceEndpoint::Loop() {
  while (running_.load()) {
    const UdpRecvResult r = socket_.RecvFrom(in_.data(), in_.size(), 20000);
    if (r.status == UdpStatus::kOk) Handle(r.size, r.from);
  }
}

void ReferenceEndpoint::Handle(std::size_t size, PeerAddress from) {
  const std::int64_t now = MonoNs();
  ReferenceRunView run;
  run.in_run = clock_.in_run.load();
  run.plant_time = clock_.plant_time.load();
  const ReferenceAction a = channel_.Handle(in_.data(), size, from, now, run);
  // Applied before the ACK goes out: an ACK means the planner can see it.
  if (a.verdict == ReferenceVerdict::kAccepted)
    stream_.Apply(channel_.accepted(), run.plant_time, clock_.has_state.load(), clock_.p_r.load(),
                  clock_.p_c.load(), now);  // the reaction latency counts from the datagram's arrival
  if (a.send_ack) Send(EncodeReferenceAck(a.ack, out_.data(), out_.size(), key_), a.to);
  if (a.send_fault) Send(EncodeFault(a.fault, out_.data(), out_.size(), key_), a.to);
}

void ReferenceEndpoint::SendShutdown(const char* reason) {
  if (!channel_.commander_live(MonoNs())) return;
  const FaultMessage f =
      MakeFault(kFaultShutdown, 0, static_cast<std::uint16_t>(channel_.settings().n_act), 0, reason);
  Send(EncodeFault(f, out_.data(), out_.size(), key_), channel_.commander());
}

void ReferenceEndpoint::Send(std::size_t len, PeerAddress to) {
  if (len) socket_.SendTo(out_.data(), len, to);
}

}  // namespace pneuma
