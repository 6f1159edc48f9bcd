#include "pneuma/hardware/relay/fault_relay.h"

#include <fmt/format.h>
#include <poll.h>
#include <signal.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

#include "pneuma/common/output_file.h"
#include "pneuma/common/signals.h"
#include "pneuma/common/latency_stats.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/hardware/protocol/wire_protocol.h"
#include "pneuma/hardware/protocol/key_file.h"

namespace pneuma {
namespace {

constexpr int kMaxChannels = 8;        // driver addresses served at once (restarts recycle the oldest)
constexpr int kMaxPending = 1024;      // datagrams held for delay spikes
constexpr int kTrackSize = 8192;       // STATEs remembered for matching replies (41 s at 200 Hz)
constexpr std::int64_t kHoldMaxNs = 20000000;       // a reordered datagram waits at most 20 ms for a successor
constexpr std::int64_t kAnswerWindowNs = 1000000000;  // unanswered after 1 s
constexpr std::int64_t kPollSliceNs = 2000000;
constexpr std::size_t kBufferSize = kMaxWireDatagramSize + 64;  // room to see oversized datagrams as such

enum Dir : int { kUp = 0, kDown = 1 };


/// Windows of a periodic fault (spikes, sensor bursts): one per interval,
/// placed at (k + 1/2) intervals with a seeded jitter of +-1/4 interval.
class Periodic {
 public:
  void Init(std::int64_t from_ns, double every_s, double length_s, std::uint64_t seed) {
    from_ = from_ns;
    every_ = static_cast<std::int64_t>(every_s * 1e9);
    length_ = static_cast<std::int64_t>(length_s * 1e9);
    rng_.seed(seed);
    k_ = 0;
    Compute();
  }
  /// Inside a window at now; *entered is set once per window.
  bool Active(std::int64_t now, bool* entered) {
    if (every_ <= 0) return false;
    while (now >= end_) {
      ++k_;
      Compute();
    }
    if (now < start_) return false;
    if (!counted_) {
      counted_ = true;
      *entered = true;
    }
    return true;
  }
  std::int64_t index() const { return k_; }

 private:
  void Compute() {
    const double jitter = (std::uniform_real_distribution<double>(0.0, 1.0)(rng_) - 0.5) * 0.5;
    start_ = from_ + static_cast<std::int64_t>((static_cast<double>(k_) + 0.5 + jitter) * static_cast<double>(every_));
    end_ = start_ + length_;
    counted_ = false;
  }
  std::int64_t from_ = 0, every_ = 0, length_ = 0, start_ = 0, end_ = 0, k_ = 0;
  bool counted_ = false;
  std::mt19937_64 rng_;
};

struct Packet {
  bool used = false;
  std::int64_t release_ns = 0;
  std::uint64_t order = 0;  // FIFO among equal release times
  int dir = kUp;
  int channel = 0;
  bool trackable = false;    // a well-formed STATE: the controller must answer it
  std::uint64_t bad_mask = 0;  // actuators this relay made bad (the reply must vent them)
  std::size_t size = 0;
  std::uint8_t bytes[kBufferSize];
};

struct Channel {
  bool used = false;
  PeerAddress driver{};
  std::unique_ptr<UdpSocket> socket;
  std::uint32_t id = 0;
  std::int64_t last_ns = 0;
  bool have_max_seq = false;
  std::uint32_t max_seq = 0;  // newest STATE seq sent upstream on this channel
};

struct Track {
  bool used = false, answered = false, check_safe = false;
  std::uint32_t channel_id = 0, seq = 0;
  std::int64_t sent_ns = 0;
  std::uint64_t bad_mask = 0;
};

class RelayRun {
 public:
  RelayRun(const RelayOptions& o, RelaySummary& s) : o_(o), s_(s) {}
  int Run();

 private:
  bool StopRequested() const { return StopSignals::received() != 0 || (o_.stop && o_.stop->load()); }
  // With a key the relay reads and re-seals datagrams as an end would; the
  // foreign copies stay authentic, so only their source is wrong.
  const AuthKey* key() const { return has_key_ ? &key_ : nullptr; }
  bool FaultsActive(std::int64_t now) const {
    return now >= faults_from_ && (faults_until_ == 0 || now < faults_until_);
  }
  RelayDirectionCounts& Counts(int dir) { return dir == kUp ? s_.up : s_.down; }
  int ChannelFor(PeerAddress driver, std::int64_t now);
  void OnDatagram(int dir, int channel, std::int64_t now);
  void Corrupt(Packet& p, RelayDirectionCounts& c);
  void RewriteSensors(Packet& p);
  void Transmit(Packet& p, std::int64_t now);
  void TrackState(const Packet& p, Channel& ch, std::int64_t now);
  void ObserveCommand(int channel, const std::uint8_t* data, std::size_t size, std::int64_t now);
  void Enqueue(const Packet& p, std::int64_t release_ns);
  void Service(std::int64_t now);
  void Drain(UdpSocket& socket, int kind, int channel);
  void Finish(std::int64_t now);
  double Uniform() { return uniform_(rng_); }

  const RelayOptions& o_;
  RelaySummary& s_;
  AuthKey key_;
  bool has_key_ = false;
  PeerAddress controller_{};
  PeerAddress bind_{};
  std::unique_ptr<UdpSocket> listen_;
  std::unique_ptr<UdpSocket> foreign_;
  Channel channels_[kMaxChannels];
  std::uint32_t next_channel_id_ = 1;
  std::uint32_t newest_channel_id_ = 0;
  std::vector<Packet> pending_;
  int pending_count_ = 0;
  std::uint64_t order_ = 0;
  Packet held_[2];
  std::int64_t held_since_[2] = {0, 0};
  Packet scratch_;
  std::vector<Track> tracks_;
  LatencyHistogram reply_us_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  Periodic spikes_, bursts_;
  int corrupt_turn_ = 0;
  std::int64_t faults_from_ = 0, faults_until_ = 0, blackout_from_ = 0;
  std::int64_t period_ns_ = 5000000;
  std::uint8_t rx_[kBufferSize];
  std::size_t rx_size_ = 0;
};

int RelayRun::ChannelFor(PeerAddress driver, std::int64_t now) {
  int free_slot = -1, oldest = 0;
  for (int i = 0; i < kMaxChannels; ++i) {
    if (channels_[i].used && channels_[i].driver == driver) {
      channels_[i].last_ns = now;
      return i;
    }
    if (!channels_[i].used && free_slot < 0) free_slot = i;
    if (channels_[i].used && channels_[i].last_ns < channels_[oldest].last_ns) oldest = i;
  }
  // A new driver address (a restarted rig): its own upstream socket, so the
  // controller sees a new peer. Cold path: a socket per restart.
  const int slot = free_slot >= 0 ? free_slot : oldest;
  Channel& ch = channels_[slot];
  ch.socket.reset();
  ch.socket = std::make_unique<UdpSocket>(PeerAddress{bind_.ip, 0});
  ch.used = true;
  ch.driver = driver;
  ch.id = next_channel_id_++;
  ch.last_ns = now;
  ch.have_max_seq = false;
  newest_channel_id_ = ch.id;
  ++s_.driver_sources;
  if (!o_.quiet)
    std::fprintf(stderr, "pneuma relay: driver %s -> upstream %s\n", FormatUdpUrl(driver).c_str(),
                 FormatUdpUrl(ch.socket->local_address()).c_str());
  return slot;
}

void RelayRun::Corrupt(Packet& p, RelayDirectionCounts& c) {
  p.trackable = false;
  p.bad_mask = 0;
  switch (corrupt_turn_++ % 3) {
    case 0: {  // one flipped byte anywhere: CRC-32 catches every single-byte error
      const std::size_t at = static_cast<std::size_t>(rng_() % p.size);
      p.bytes[at] ^= static_cast<std::uint8_t>(1 + rng_() % 255);
      ++c.flipped;
      break;
    }
    case 1:
      p.bytes[0] ^= 0x01;  // "PNM1" no more: checked before the CRC
      ++c.bad_magic;
      break;
    default:
      if (p.size > 1) p.size = 1 + static_cast<std::size_t>(rng_() % (p.size - 1));
      ++c.truncated;
      break;
  }
}

void RelayRun::RewriteSensors(Packet& p) {
  StateMessage st;
  if (DecodeState(p.bytes, p.size, &st, key()) != DecodeResult::kOk) return;
  const int n = st.header.n_act;
  const auto kind = static_cast<SensorFault>(bursts_.index() % kSensorFaultKinds);
  // The actuator hit follows the burst (seeded), so a burst is one episode.
  const int a = static_cast<int>((static_cast<std::uint64_t>(bursts_.index()) * 2654435761u + o_.faults.seed) %
                                 static_cast<std::uint64_t>(n));
  std::uint64_t mask = std::uint64_t{1} << a;
  switch (kind) {
    case SensorFault::kNanPressure: st.p[a] = std::numeric_limits<double>::quiet_NaN(); break;
    case SensorFault::kInfVolume: st.v[a] = std::numeric_limits<double>::infinity(); break;
    case SensorFault::kNegativePressure: st.p[a] = -2e5; break;
    case SensorFault::kZeroVolume: st.v[a] = 0.0; break;
    case SensorFault::kInvalidFlag: st.valid[a] = false; break;
    case SensorFault::kBadSupply:
      st.p_c = std::numeric_limits<double>::quiet_NaN();
      mask = n == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << n) - 1;
      break;
    case SensorFault::kOutOfRange:
      st.p[a] = 1e7;
      st.v[a] = 1.0;
      mask = 0;  // valid by the spec's rules: only the bounds of the reply can be checked
      break;
    case SensorFault::kValidByte: break;
  }
  const std::size_t size = EncodeState(st, p.bytes, sizeof p.bytes, key());
  if (size == 0) return;  // cannot happen: st decoded, and EncodeState carries non-finite sensors
  p.size = size;
  if (kind == SensorFault::kValidByte) {
    p.bytes[kHeaderSize + 16 + 25 * static_cast<std::size_t>(a) + 24] = 2;
    // Sealed (and tagged with a key): the controller's payload check must catch it.
    p.size = SealDatagram(p.bytes, p.size - (key() ? kAuthTagSize : 0), sizeof p.bytes, key());
    p.trackable = false;
    mask = 0;
  }
  p.bad_mask = mask;
  ++s_.sensor[static_cast<std::size_t>(kind)];
}

void RelayRun::TrackState(const Packet& p, Channel& ch, std::int64_t now) {
  Header h;
  if (DecodeHeader(p.bytes, p.size, &h, key()) != DecodeResult::kOk) return;
  if (ch.id != newest_channel_id_) {
    ++s_.states_orphaned;  // an older run's STATE after a restart: the controller drops it
    return;
  }
  const bool in_order = !ch.have_max_seq || SeqNewer(h.seq, ch.max_seq);
  if (in_order) {
    ch.max_seq = h.seq;
    ch.have_max_seq = true;
  }
  Track& t = tracks_[h.seq % kTrackSize];
  if (t.used && t.channel_id == ch.id && t.seq == h.seq) return;  // a duplicate: the first copy counts
  if (t.used && !t.answered) ++s_.states_unanswered;
  t.used = true;
  t.answered = false;
  // Only a STATE that is the newest when the controller reads it must be
  // answered from its own (bad) sensors; an older one gets the newest's command.
  t.check_safe = in_order && p.bad_mask != 0;
  t.bad_mask = p.bad_mask;
  t.channel_id = ch.id;
  t.seq = h.seq;
  t.sent_ns = now;
  ++s_.states_tracked;
}

void RelayRun::ObserveCommand(int channel, const std::uint8_t* data, std::size_t size, std::int64_t now) {
  CommandMessage cmd;
  if (DecodeCommand(data, size, &cmd, key()) != DecodeResult::kOk) {
    ++s_.malformed_from_controller;  // includes a non-finite u
    return;
  }
  ++s_.commands_checked;
  bool out = false;
  for (int i = 0; i < cmd.header.n_act; ++i) {
    const double u = cmd.u[i];
    if (s_.commands_checked == 1 && i == 0) s_.u_seen_min = s_.u_seen_max = u;
    s_.u_seen_min = std::min(s_.u_seen_min, u);
    s_.u_seen_max = std::max(s_.u_seen_max, u);
    if (!(u >= o_.u_min && u <= o_.u_max)) out = true;
  }
  if (out) ++s_.commands_out_of_bounds;
  const Channel& ch = channels_[channel];
  Track& t = tracks_[cmd.header.seq % kTrackSize];
  if (!t.used || t.answered || t.channel_id != ch.id || t.seq != cmd.header.seq) return;
  t.answered = true;
  ++s_.states_answered;
  const std::int64_t latency = now - t.sent_ns;
  reply_us_.Add(static_cast<double>(latency) * 1e-3);
  if (latency > period_ns_) ++s_.replies_late;
  if (t.check_safe) {
    ++s_.sensor_replies_checked;
    bool safe = (cmd.header.flags & kCommandFlagSafeValue) != 0;
    for (int i = 0; i < cmd.header.n_act; ++i)
      if ((t.bad_mask >> i) & 1u) safe = safe && cmd.u[i] == o_.u_safe;
    if (safe) ++s_.sensor_replies_safe;
  }
}

void RelayRun::Transmit(Packet& p, std::int64_t now) {
  Channel& ch = channels_[p.channel];
  if (ch.used) {
    if (p.dir == kUp) {
      ch.socket->SendTo(p.bytes, p.size, controller_);
      if (p.trackable) TrackState(p, ch, now);
    } else {
      listen_->SendTo(p.bytes, p.size, ch.driver);
    }
    ++Counts(p.dir).sent;
  }
  // A datagram held back for reordering goes right after its successor.
  Packet& held = held_[p.dir];
  if (&p != &held && held.used) {
    held.used = false;
    Transmit(held, now);
  }
}

void RelayRun::Enqueue(const Packet& p, std::int64_t release_ns) {
  for (Packet& slot : pending_) {
    if (slot.used) continue;
    std::memcpy(&slot, &p, sizeof(Packet));  // Packet is trivially copyable
    slot.used = true;
    slot.release_ns = release_ns;
    slot.order = order_++;
    ++pending_count_;
    return;
  }
  ++Counts(p.dir).queue_full;
  Packet copy;
  std::memcpy(&copy, &p, sizeof(Packet));
  Transmit(copy, release_ns);
}

void RelayRun::OnDatagram(int dir, int channel, std::int64_t now) {
  RelayDirectionCounts& c = Counts(dir);
  ++c.received;
  Packet& p = scratch_;
  p.used = false;
  p.dir = dir;
  p.channel = channel;
  p.size = rx_size_;
  p.bad_mask = 0;
  std::memcpy(p.bytes, rx_, rx_size_);
  Header h;
  const bool ok = DecodeHeader(p.bytes, p.size, &h, key()) == DecodeResult::kOk;
  p.trackable = dir == kUp && ok && h.type == MessageType::kState;
  if (dir == kUp && ok && h.type == MessageType::kHello) ++s_.hellos_up;
  if (dir == kDown) {
    // Observe what the controller sent before any fault touches it.
    if (!ok) ++s_.malformed_from_controller;
    else if (h.type == MessageType::kCommand) ObserveCommand(channel, p.bytes, p.size, now);
    else if (h.type == MessageType::kHello) ++s_.hello_replies_down;
  }
  if (!FaultsActive(now)) {
    Transmit(p, now);
    return;
  }
  const RelayFaults& f = o_.faults;
  if (blackout_from_ != 0 && now >= blackout_from_) {
    ++c.blackout;
    return;
  }
  bool entered = false;
  const bool spike = spikes_.Active(now, &entered);
  if (entered) ++s_.spikes;
  entered = false;
  const bool burst = bursts_.Active(now, &entered);
  if (entered) ++s_.sensor_bursts;

  double x = Uniform();  // loss, corruption and reordering exclude each other
  if (x < f.loss) {
    ++c.lost;
    return;
  }
  x -= f.loss;
  bool reorder = false, corrupted = false;
  if (x < f.corrupt) {
    Corrupt(p, c);
    corrupted = true;
  } else if (x - f.corrupt < f.reorder) {
    reorder = true;
  }
  const bool is_state = dir == kUp && ok && h.type == MessageType::kState;
  bool intact = !corrupted;
  if (is_state && p.trackable && burst) {
    RewriteSensors(p);
    intact = p.trackable;  // a sealed protocol error (valid byte 2) counts as corrupted
  }
  // Only intact datagrams are duplicated, so each corruption reaches the
  // receiver once and its drop counters can be checked against ours exactly.
  const bool dup = Uniform() < f.duplicate && intact;
  if (is_state && p.trackable && Uniform() < f.foreign) {
    // The same STATE from a stranger's address: the controller must drop it.
    foreign_->SendTo(p.bytes, p.size, controller_);
    ++s_.foreign_sent;
  }
  if (spike) {
    ++c.delayed;
    Enqueue(p, now + static_cast<std::int64_t>(f.spike_delay_s * 1e9));
    if (dup) {
      ++c.duplicated;
      Enqueue(p, now + static_cast<std::int64_t>(f.spike_delay_s * 1e9));
    }
    return;
  }
  if (reorder && !held_[dir].used) {
    ++c.reordered;
    std::memcpy(&held_[dir], &p, sizeof(Packet));
    held_[dir].used = true;
    held_since_[dir] = now;
    return;
  }
  Transmit(p, now);
  if (dup) {
    ++c.duplicated;
    Transmit(p, now);
  }
}

void RelayRun::Service(std::int64_t now) {
  while (pending_count_ > 0) {
    Packet* next = nullptr;
    for (Packet& slot : pending_)
      if (slot.used && slot.release_ns <= now &&
          (!next || slot.release_ns < next->release_ns ||
           (slot.release_ns == next->release_ns && slot.order < next->order)))
        next = &slot;
    if (!next) break;
    next->used = false;
    --pending_count_;
    Transmit(*next, now);
  }
  for (int dir = 0; dir < 2; ++dir) {
    if (held_[dir].used && now - held_since_[dir] > kHoldMaxNs) {
      held_[dir].used = false;
      Transmit(held_[dir], now);
    }
  }
}

// kind 0: the driver-facing socket, 1: an upstream channel, 2: the foreign socket.
void RelayRun::Drain(UdpSocket& socket, int kind, int channel) {
  for (;;) {
    const UdpRecvResult r = socket.RecvFrom(rx_, sizeof rx_, 0);
    if (r.status == UdpStatus::kTimeout || r.status == UdpStatus::kError) return;
    if (r.status == UdpStatus::kTruncated) continue;  // larger than any protocol datagram + 64
    const std::int64_t now = MonoNs();
    rx_size_ = r.size;
    if (kind == 0) {
      int ch = -1;
      try {
        ch = ChannelFor(r.from, now);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "pneuma relay: %s\n", e.what());
        continue;
      }
      OnDatagram(kUp, ch, now);
    } else if (kind == 1) {
      if (r.from != controller_) continue;
      OnDatagram(kDown, channel, now);
    } else {
      Header h;
      if (DecodeHeader(rx_, r.size, &h, key()) == DecodeResult::kOk && h.type == MessageType::kCommand) {
        ++s_.foreign_commands;  // must stay 0: the controller answers only its run's peer
      } else if (DecodeHeader(rx_, r.size, &h, key()) == DecodeResult::kOk && h.type == MessageType::kFault) {
        ++s_.foreign_faults;
      } else {
        ++s_.foreign_other;
      }
    }
    Service(now);
  }
}

void RelayRun::Finish(std::int64_t now) {
  for (const Track& t : tracks_) {
    if (!t.used || t.answered) continue;
    if (now - t.sent_ns > kAnswerWindowNs) ++s_.states_unanswered;
    else ++s_.states_pending;
  }
  s_.reply_us_p50 = reply_us_.Quantile(0.5);
  s_.reply_us_p99 = reply_us_.Quantile(0.99);
  s_.reply_us_max = reply_us_.max();
  s_.wall_s = static_cast<double>(now - s_.started_mono_ns) * 1e-9;
}

int RelayRun::Run() {
  const RelayFaults& f = o_.faults;
  auto prob = [](double p) { return std::isfinite(p) && p >= 0 && p <= 1; };
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0; };
  if (!prob(f.loss) || !prob(f.duplicate) || !prob(f.reorder) || !prob(f.corrupt) || !prob(f.foreign) ||
      f.loss + f.corrupt + f.reorder > 1) {
    std::fprintf(stderr, "pneuma relay: error: fault probabilities must be in [0, 1], loss + corrupt + reorder <= 1\n");
    return kRelayExitBadInput;
  }
  if (!nonneg(f.from_s) || !nonneg(f.until_s) || (f.until_s > 0 && f.until_s <= f.from_s) ||
      !nonneg(f.spike_every_s) || !nonneg(f.spike_length_s) || !nonneg(f.spike_delay_s) ||
      !nonneg(f.sensor_every_s) || !nonneg(f.sensor_length_s) || !nonneg(o_.duration_s) || !nonneg(f.blackout_s) ||
      (f.blackout_s > 0 && f.until_s <= 0) ||
      !(std::isfinite(o_.rate_hz) && o_.rate_hz > 0) || !(o_.u_min <= o_.u_max)) {
    std::fprintf(stderr,
                 "pneuma relay: error: times must be >= 0 (faults-until > faults-from when given; a blackout "
                 "needs faults-until), rate > 0, u-min <= u-max\n");
    return kRelayExitBadInput;
  }
  try {
    controller_ = ParseUdpUrl(o_.to);
    if (controller_.port == 0) throw std::invalid_argument("--to needs a port other than 0");
    bind_ = ParseUdpUrl(o_.bind);
    if (!o_.key_file.empty()) {
      key_ = LoadKeyFile(o_.key_file);
      has_key_ = true;
    }
    listen_ = std::make_unique<UdpSocket>(o_.listen);
    for (const PeerAddress a : {listen_->local_address(), bind_})
      if (const std::string w = UnauthenticatedBindWarning("pneuma relay", a, has_key_); !w.empty())
        std::fprintf(stderr, "%s\n", w.c_str());
    foreign_ = std::make_unique<UdpSocket>(PeerAddress{bind_.ip, 0});
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "pneuma relay: error: %s\n", e.what());
    return kRelayExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pneuma relay: error: %s\n", e.what());
    return kRelayExitRuntimeError;
  }
  pending_.resize(kMaxPending);
  tracks_.resize(kTrackSize);
  rng_.seed(f.seed);
  period_ns_ = static_cast<std::int64_t>(1e9 / o_.rate_hz);
  const std::int64_t start = MonoNs();
  s_.started_mono_ns = start;
  faults_from_ = start + static_cast<std::int64_t>(f.from_s * 1e9);
  faults_until_ = f.until_s > 0 ? start + static_cast<std::int64_t>(f.until_s * 1e9) : 0;
  if (faults_until_ != 0 && f.blackout_s > 0)
    blackout_from_ = std::max(faults_from_, faults_until_ - static_cast<std::int64_t>(f.blackout_s * 1e9));
  s_.faults_from_mono_ns = faults_from_;
  s_.faults_until_mono_ns = faults_until_;
  spikes_.Init(faults_from_, f.spike_every_s, f.spike_length_s, f.seed ^ 0x5350494bull);
  bursts_.Init(faults_from_, f.sensor_every_s, f.sensor_length_s, f.seed ^ 0x53454e53ull);
  if (o_.on_bound) o_.on_bound(listen_->local_port(), o_.on_bound_ctx);
  if (!o_.quiet)
    std::fprintf(stderr,
                 "pneuma relay: %s <-> controller %s; faults %.3g..%s s: loss %.3g, duplicate %.3g, reorder %.3g, "
                 "corrupt %.3g, foreign %.3g, spikes every %.3g s, sensor bursts every %.3g s, seed %llu\n",
                 FormatUdpUrl(listen_->local_address()).c_str(), FormatUdpUrl(controller_).c_str(), f.from_s,
                 f.until_s > 0 ? fmt::format("{:.3g}", f.until_s).c_str() : "end", f.loss, f.duplicate, f.reorder,
                 f.corrupt, f.foreign, f.spike_every_s, f.sensor_every_s, static_cast<unsigned long long>(f.seed));

  const std::int64_t end = o_.duration_s > 0 ? start + static_cast<std::int64_t>(o_.duration_s * 1e9) : 0;
  pollfd fds[2 + kMaxChannels];
  int fd_channel[2 + kMaxChannels];
  for (;;) {
    std::int64_t now = MonoNs();
    if (StopRequested() || (end != 0 && now >= end)) break;
    Service(now);
    std::int64_t wait = kPollSliceNs;
    if (pending_count_ > 0)
      for (const Packet& slot : pending_)
        if (slot.used) wait = std::min(wait, slot.release_ns - now);
    for (int dir = 0; dir < 2; ++dir)
      if (held_[dir].used) wait = std::min(wait, held_since_[dir] + kHoldMaxNs - now);
    wait = std::max<std::int64_t>(wait, 0);
    int nfds = 0;
    fds[nfds] = {listen_->fd(), POLLIN, 0};
    fd_channel[nfds++] = -1;
    fds[nfds] = {foreign_->fd(), POLLIN, 0};
    fd_channel[nfds++] = -2;
    for (int i = 0; i < kMaxChannels; ++i) {
      if (!channels_[i].used) continue;
      fds[nfds] = {channels_[i].socket->fd(), POLLIN, 0};
      fd_channel[nfds++] = i;
    }
    timespec ts{static_cast<time_t>(wait / 1000000000), static_cast<long>(wait % 1000000000)};
    const int rc = ppoll(fds, static_cast<nfds_t>(nfds), &ts, nullptr);
    if (rc <= 0) continue;  // timeout or EINTR (a signal: the loop head decides)
    for (int i = 0; i < nfds; ++i) {
      if (!(fds[i].revents & POLLIN)) continue;
      if (fd_channel[i] == -1) Drain(*listen_, 0, 0);
      else if (fd_channel[i] == -2) Drain(*foreign_, 2, 0);
      else if (channels_[fd_channel[i]].used) Drain(*channels_[fd_channel[i]].socket, 1, fd_channel[i]);
    }
  }
  // Flush what is held, so nothing injected is left uncounted in flight.
  const std::int64_t now = MonoNs();
  for (Packet& slot : pending_)
    if (slot.used) slot.release_ns = now;
  Service(now);
  for (int dir = 0; dir < 2; ++dir)
    if (held_[dir].used) {
      held_[dir].used = false;
      Transmit(held_[dir], now);
    }
  Finish(MonoNs());
  return kRelayExitOk;
}

std::string DirectionJson(const RelayDirectionCounts& c) {
  return fmt::format(
      "{{\"received\":{},\"sent\":{},\"lost\":{},\"duplicated\":{},\"reordered\":{},\"delayed\":{},"
      "\"flipped\":{},\"bad_magic\":{},\"truncated\":{},\"queue_full\":{},\"blackout\":{}}}",
      c.received, c.sent, c.lost, c.duplicated, c.reordered, c.delayed, c.flipped, c.bad_magic, c.truncated,
      c.queue_full, c.blackout);
}

}  // namespace

const char* SensorFaultName(SensorFault kind) {
  switch (kind) {
    case SensorFault::kNanPressure: return "nan_pressure";
    case SensorFault::kInfVolume: return "inf_volume";
    case SensorFault::kNegativePressure: return "negative_pressure";
    case SensorFault::kZeroVolume: return "zero_volume";
    case SensorFault::kInvalidFlag: return "invalid_flag";
    case SensorFault::kBadSupply: return "bad_supply";
    case SensorFault::kOutOfRange: return "out_of_range";
    case SensorFault::kValidByte: return "valid_byte";
  }
  return "unknown";
}

std::string RelaySummaryJson(const RelaySummary& s) {
  std::string sensor;
  for (int k = 0; k < kSensorFaultKinds; ++k)
    sensor += fmt::format("{}\"{}\":{}", k ? "," : "", SensorFaultName(static_cast<SensorFault>(k)), s.sensor[k]);
  return fmt::format(
      "{{\"up\":{},\"down\":{},\"sensor\":{{{}}},\"spikes\":{},\"sensor_bursts\":{},\"foreign_sent\":{},"
      "\"foreign_commands\":{},\"foreign_faults\":{},\"foreign_other\":{},\"driver_sources\":{},\"hellos_up\":{},"
      "\"hello_replies_down\":{},\"states_tracked\":{},\"states_answered\":{},\"states_unanswered\":{},"
      "\"states_pending\":{},\"states_orphaned\":{},\"replies_late\":{},\"reply_us\":{{\"p50\":{},\"p99\":{},"
      "\"max\":{}}},\"commands_checked\":{},\"commands_out_of_bounds\":{},\"u_seen\":[{},{}],"
      "\"sensor_replies_checked\":{},\"sensor_replies_safe\":{},\"malformed_from_controller\":{},"
      "\"started_mono_ns\":{},\"faults_from_mono_ns\":{},\"faults_until_mono_ns\":{},\"wall_s\":{}}}",
      DirectionJson(s.up), DirectionJson(s.down), sensor, s.spikes, s.sensor_bursts, s.foreign_sent,
      s.foreign_commands, s.foreign_faults, s.foreign_other, s.driver_sources, s.hellos_up, s.hello_replies_down,
      s.states_tracked, s.states_answered, s.states_unanswered, s.states_pending, s.states_orphaned, s.replies_late,
      s.reply_us_p50, s.reply_us_p99, s.reply_us_max, s.commands_checked, s.commands_out_of_bounds, s.u_seen_min,
      s.u_seen_max, s.sensor_replies_checked, s.sensor_replies_safe, s.malformed_from_controller, s.started_mono_ns,
      s.faults_from_mono_ns, s.faults_until_mono_ns, s.wall_s);
}

int RunRelay(const RelayOptions& options, RelaySummary* summary) {
  RelaySummary local;
  RelaySummary& s = summary ? *summary : local;
  s = RelaySummary{};
  int code = kRelayExitRuntimeError;
  try {
    const StopSignals signals(options.install_signal_handlers);
    auto run = std::make_unique<RelayRun>(options, s);  // large buffers: on the heap, not the stack
    code = run->Run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pneuma relay: error: %s\n", e.what());
    code = kRelayExitRuntimeError;
  }
  if (code != kRelayExitOk) return code;
  const std::string json = RelaySummaryJson(s);
  if (!options.quiet) {
    const auto& u = s.up;
    const auto& d = s.down;
    std::uint64_t sensor = 0;
    for (auto n : s.sensor) sensor += n;
    std::fprintf(stderr,
                 "pneuma relay: up %llu/%llu sent (lost %llu, dup %llu, reordered %llu, delayed %llu, corrupted %llu); "
                 "down %llu/%llu (lost %llu, dup %llu, reordered %llu, delayed %llu, corrupted %llu); "
                 "%llu sensor rewrites in %llu bursts, %llu spikes, %llu foreign; controller answered %llu/%llu "
                 "tracked STATEs (%llu unanswered, %llu late), %llu commands out of bounds\n",
                 (unsigned long long)u.sent, (unsigned long long)u.received, (unsigned long long)u.lost,
                 (unsigned long long)u.duplicated, (unsigned long long)u.reordered, (unsigned long long)u.delayed,
                 (unsigned long long)(u.flipped + u.bad_magic + u.truncated), (unsigned long long)d.sent,
                 (unsigned long long)d.received, (unsigned long long)d.lost, (unsigned long long)d.duplicated,
                 (unsigned long long)d.reordered, (unsigned long long)d.delayed,
                 (unsigned long long)(d.flipped + d.bad_magic + d.truncated), (unsigned long long)sensor,
                 (unsigned long long)s.sensor_bursts, (unsigned long long)s.spikes, (unsigned long long)s.foreign_sent,
                 (unsigned long long)s.states_answered, (unsigned long long)s.states_tracked,
                 (unsigned long long)s.states_unanswered, (unsigned long long)s.replies_late,
                 (unsigned long long)s.commands_out_of_bounds);
  }
  if (!options.summary_path.empty()) {
    try {  // whole or nothing, never replacing a file created meanwhile (common/output_file.h)
      WriteFileAtomic(options.summary_path, json + "\n", options.force);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "pneuma relay: error: %s\n", e.what());
      return kRelayExitRuntimeError;
    }
  }
  return kRelayExitOk;
}

}  // namespace pneuma
