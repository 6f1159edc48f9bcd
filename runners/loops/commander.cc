#include "pneuma/runners/loops/commander.h"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include "pneuma/common/clock.h"
#include "pneuma/common/input_file.h"
#include "pneuma/common/quantile.h"
#include "pneuma/hardware/protocol/key_file.h"
#include "pneuma/hardware/protocol/reference_channel.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/hardware/protocol/wire_protocol.h"
#include "pneuma/problems/reference.h"

namespace pneuma {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ---- CSV ----

class CsvTargets final : public TargetSource {
 public:
  CsvTargets(std::vector<double> t, std::vector<double> v, int channels)
      : t_(std::move(t)), v_(std::move(v)), channels_(channels) {}
  int channels() const override { return channels_; }
  void At(double t, double, double* out) const override {
    const auto after = std::upper_bound(t_.begin(), t_.end(), t);
    const size_t n = static_cast<size_t>(channels_);
    if (after == t_.begin() || after == t_.end()) {
      const size_t k = after == t_.begin() ? 0 : t_.size() - 1;
      std::copy(v_.begin() + k * n, v_.begin() + (k + 1) * n, out);
      return;
    }
    const size_t k = static_cast<size_t>(after - t_.begin()) - 1;
    const double w = (t - t_[k]) / (t_[k + 1] - t_[k]);
    for (size_t c = 0; c < n; ++c) out[c] = v_[k * n + c] + w * (v_[(k + 1) * n + c] - v_[k * n + c]);
  }

 private:
  std::vector<double> t_, v_;
  int channels_;
};

std::vector<std::string> SplitFields(const std::string& line) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    std::string f = line.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const size_t a = f.find_first_not_of(" \t\r"), b = f.find_last_not_of(" \t\r");
    out.push_back(a == std::string::npos ? "" : f.substr(a, b - a + 1));
    if (comma == std::string::npos) return out;
    start = comma + 1;
  }
}

// A whole field as a finite number, or false.
bool ParseNumber(const std::string& field, double* x) {
  if (field.empty()) return false;
  errno = 0;
  char* end = nullptr;
  *x = std::strtod(field.c_str(), &end);
  return errno == 0 && end == field.c_str() + field.size() && std::isfinite(*x);
}

// ---- generators ----

double Uniform(std::uint64_t seed, std::uint64_t i) { return SeededUniform(seed, i); }

class Generator final : public TargetSource {
 public:
  Generator(const GeneratorSpec& s, int n_act, bool torque) : s_(s), n_act_(n_act), torque_(torque) {}
  int channels() const override { return n_act_; }
  void At(double t, double now, double* out) const override {
    for (int c = 0; c < n_act_; ++c) {
      if (torque_ && c % 2 == 1) {
        out[c] = s_.p_cc;
        continue;
      }
      out[c] = Value(torque_ ? c / 2 : c, t, now);
    }
  }

 private:
  double Value(int signal, double t, double now) const {
    const double mid = 0.5 * (s_.low + s_.high), half = 0.5 * (s_.high - s_.low);
    const std::uint64_t seed = s_.seed + static_cast<std::uint64_t>(signal) * 0x9E3779B97F4A7C15ull;
    if (s_.kind == "sine") return mid + half * std::sin(2 * kPi * t / s_.period);
    if (s_.kind == "step") {
      const double k = std::max(0.0, std::floor(t / s_.period));
      return s_.low + (s_.high - s_.low) * Uniform(seed, static_cast<std::uint64_t>(k));
    }
    if (s_.kind == "gesture") return Gesture(signal, t, now);
    // jump: the regime in force at `now` (not at t) rules the whole window,
    // so the future the controller was told changes at once at each jump.
    const std::uint64_t r = Regime(seed, now);
    const double amp = 0.5 * half;
    const double offset = s_.low + amp + (s_.high - s_.low - 2 * amp) * Uniform(seed ^ 0xA5A5u, r);
    const double phase = 2 * kPi * Uniform(seed ^ 0x5A5Au, r);
    return offset + amp * std::sin(2 * kPi * t / s_.period + phase);
  }
  // A hand gesture: every joint moves smoothly (a sine of amplitude
  // (high - low) / 4 around its own posture, phases spread along the hand
  // so the fingers move as a wave) and, at instants shared by all joints,
  // the whole hand takes a new posture: every joint's future changes at once.
  double Gesture(int signal, double t, double now) const {
    const int signals = torque_ ? n_act_ / 2 : n_act_;
    const std::uint64_t r = Regime(s_.seed, now);  // one regime for the whole hand
    const std::uint64_t joint_seed = s_.seed + static_cast<std::uint64_t>(signal) * 0x9E3779B97F4A7C15ull;
    const double amp = 0.25 * (s_.high - s_.low);
    const double posture = s_.low + amp + (s_.high - s_.low - 2 * amp) * Uniform(joint_seed ^ 0xA5A5u, r);
    const double wave = 2 * kPi * (Uniform(s_.seed ^ 0x5A5Au, r) + static_cast<double>(signal) / signals);
    return posture + amp * std::sin(2 * kPi * t / s_.period + wave);
  }
  // Index of the regime at time t: exponential gaps of mean `period`.
  std::uint64_t Regime(std::uint64_t seed, double t) const {
    double at = 0;
    std::uint64_t i = 0;
    while (i < 1000000) {
      at += -s_.period * std::log(1.0 - Uniform(seed ^ 0x1234u, i));
      if (at > t) return i;
      ++i;
    }
    return i;
  }
  GeneratorSpec s_;
  int n_act_;
  bool torque_;
};

std::int64_t WallNs() { return MonoNs(); }

}  // namespace

std::unique_ptr<TargetSource> ParseTargetCsv(const std::string& text, const std::string& file) {
  std::vector<double> t, v;
  int channels = -1, line_no = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    const std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;  // blank
    const std::vector<std::string> f = SplitFields(line);
    double x;
    if (line_no == 1 && !ParseNumber(f[0], &x)) continue;  // the header
    const int ch = static_cast<int>(f.size()) - 1;
    if (channels < 0 && ch < 1)
      throw std::invalid_argument(fmt::format("{}:{}: expected t and at least one channel", file, line_no));
    if (channels < 0) channels = ch;
    if (ch != channels)
      throw std::invalid_argument(fmt::format("{}:{}: expected {} columns (t + {} channels), got {}", file, line_no,
                                              channels + 1, channels, f.size()));
    for (size_t i = 0; i < f.size(); ++i) {
      if (!ParseNumber(f[i], &x))
        throw std::invalid_argument(
            fmt::format("{}:{}: column {}: expected a finite number, got '{}'", file, line_no, i + 1, f[i]));
      if (i == 0) {
        if (x < 0) throw std::invalid_argument(fmt::format("{}:{}: t {} s: expected >= 0", file, line_no, x));
        if (!t.empty() && !(x > t.back()))
          throw std::invalid_argument(
              fmt::format("{}:{}: t {} s: expected strictly after the previous row's {} s", file, line_no, x, t.back()));
        t.push_back(x);
      } else {
        v.push_back(x);
      }
    }
  }
  if (t.empty()) throw std::invalid_argument(fmt::format("{}: no rows (expected t, ch0, ch1, ...)", file));
  return std::make_unique<CsvTargets>(std::move(t), std::move(v), channels);
}

std::unique_ptr<TargetSource> LoadTargetCsv(const std::string& path) {
  try {
    return ParseTargetCsv(ReadInputFile(path, kMaxLogFileBytes, "--file"), path);
  } catch (const InputFileError& e) {
    throw std::invalid_argument(e.what());
  }
}

std::unique_ptr<TargetSource> MakeGenerator(const GeneratorSpec& s, int n_act, bool torque) {
  if (s.kind != "step" && s.kind != "sine" && s.kind != "jump" && s.kind != "gesture")
    throw std::invalid_argument(fmt::format("--generator: expected step, sine, jump or gesture, got '{}'", s.kind));
  if (!(std::isfinite(s.period) && s.period > 0))
    throw std::invalid_argument("--period: expected a finite number of seconds > 0");
  if (!(std::isfinite(s.low) && std::isfinite(s.high) && s.low <= s.high))
    throw std::invalid_argument("--low/--high: expected finite numbers with low <= high");
  if (torque) {
    if (std::fabs(s.low) > kMaxReferenceTorqueNm || std::fabs(s.high) > kMaxReferenceTorqueNm)
      throw std::invalid_argument("--low/--high: torque mode takes N m in [-100, 100]");
    if (!(s.p_cc > 0 && s.p_cc <= kMaxReferencePressurePa))
      throw std::invalid_argument("--p-cc: expected a pressure in (0, 2e6] Pa");
  } else if (!(s.low > 0 && s.high <= kMaxReferencePressurePa)) {
    throw std::invalid_argument("--low/--high: pressure mode takes Pa in (0, 2e6]");
  }
  return std::make_unique<Generator>(s, n_act, torque);
}

nlohmann::json CommanderSummary::ToJson() const {
  return {{"sent", sent},
          {"acked", acked},
          {"repeated_acks", repeated_acks},
          {"unanswered", unanswered},
          {"faults",
           {{"1", faults[1]}, {"2", faults[2]}, {"3", faults[3]}, {"4", faults[4]}, {"5", faults[5]},
            {"6", faults[6]}, {"other", faults[0]}}},
          {"first_fault", first_fault},
          {"ack_rtt_ms_p50", rtt_ms_p50},
          {"ack_rtt_ms_p99", rtt_ms_p99},
          {"ack_rtt_ms_max", rtt_ms_max},
          {"t_plant_first", t_plant_first},
          {"t_plant_last", t_plant_last},
          {"shutdown", shutdown}};
}

namespace {

class Commander {
 public:
  Commander(const TargetSource& source, const CommanderOptions& o)
      : source_(source),
        o_(o),
        socket_(ParseUdpUrl(o.bind)),
        to_(ParseUdpUrl(o.to)),
        has_key_(!o.key_file.empty()),
        msg_(std::make_unique<ReferenceMessage>()),
        out_(kMaxReferenceWireSize),
        sent_ns_(kWindow, 0) {
    if (has_key_) key_ = LoadKeyFile(o.key_file);
    const int cap = static_cast<int>((kMaxReferencePayload - kReferenceFixedLength) / (8u * o.n_act));
    n_points_ = std::min({kMaxReferencePoints, static_cast<int>(std::floor(o.horizon_s / o.dt + 1e-9)) + 1, cap});
    rtt_ms_.reserve(static_cast<size_t>(o.rate_hz * o.duration_s) + 16);
  }

  CommanderSummary Run() {
    const std::int64_t start = WallNs(), end = start + static_cast<std::int64_t>(o_.duration_s * 1e9);
    const std::int64_t period = static_cast<std::int64_t>(1e9 / o_.rate_hz);
    std::int64_t next = start;
    // A FAULT 6 (the controller stopped) is counted, not the end: a
    // controller restarted on the same port takes the stream up again.
    while (!(o_.stop && o_.stop->load())) {
      const std::int64_t now = WallNs();
      if (now >= end) break;
      if (now >= next) {
        SendWindow((now - start) * 1e-9, now);
        next += period;
        if (next < now) next = now + period;  // fell behind: no burst to catch up
      }
      Receive(std::min(next, end) - WallNs());
    }
    Receive(100000000);  // the last ACKs (0.1 s)
    Finish();
    return s_;
  }

 private:
  static constexpr size_t kWindow = 4096;  // send times kept by seq, for the round trip

  void SendWindow(double tau, std::int64_t now) {
    ReferenceMessage& m = *msg_;
    m.header.seq = ++seq_;
    m.header.n_act = static_cast<std::uint16_t>(o_.n_act);
    m.header.t_ns = static_cast<std::uint64_t>(now);
    m.mode = o_.torque ? kReferenceModeTorque : kReferenceModePressure;
    m.n_points = static_cast<std::uint16_t>(n_points_);
    m.t_start = -1.0;  // "now": the controller anchors each window at its receipt
    m.dt = o_.dt;
    for (int k = 0; k < n_points_; ++k) source_.At(tau + k * o_.dt, tau, m.values.data() + k * o_.n_act);
    const size_t len = EncodeReference(m, out_.data(), out_.size(), has_key_ ? &key_ : nullptr);
    if (len == 0) throw std::invalid_argument("REFERENCE does not fit 65000 bytes: lower --horizon or raise --dt");
    socket_.SendTo(out_.data(), len, to_);
    sent_ns_[m.header.seq % kWindow] = now;
    ++s_.sent;
  }

  void Receive(std::int64_t wait_ns) {
    std::uint8_t in[kMaxWireDatagramSize];
    do {
      const UdpRecvResult r = socket_.RecvFrom(in, sizeof in, std::max<std::int64_t>(0, wait_ns / 1000));
      if (r.status != UdpStatus::kOk) return;
      Handle(in, r.size);
      wait_ns = 0;  // drain what is there, then back to the schedule
    } while (true);
  }

  void Handle(const std::uint8_t* in, size_t size) {
    const AuthKey* key = has_key_ ? &key_ : nullptr;
    ReferenceAckMessage ack;
    FaultMessage fault;
    if (DecodeReferenceAck(in, size, &ack, key) == DecodeResult::kOk) {
      if (have_ack_ && !SeqNewer(ack.header.seq, last_ack_seq_)) {
        ++s_.repeated_acks;
        return;
      }
      have_ack_ = true;
      last_ack_seq_ = ack.header.seq;
      ++s_.acked;
      if (seq_ - ack.header.seq < kWindow)
        rtt_ms_.push_back((WallNs() - sent_ns_[ack.header.seq % kWindow]) * 1e-6);
      if (s_.t_plant_first < 0) s_.t_plant_first = ack.t_plant;
      s_.t_plant_last = ack.t_plant;
    } else if (DecodeFault(in, size, &fault, key) == DecodeResult::kOk) {
      ++s_.faults[fault.code >= 1 && fault.code <= 6 ? fault.code : 0];
      if (s_.first_fault.empty()) s_.first_fault = std::string(fault.Reason());
      if (fault.code == kFaultShutdown) s_.shutdown = true;
    }
  }

  void Finish() {
    s_.unanswered = s_.sent > s_.acked ? s_.sent - s_.acked : 0;
    if (rtt_ms_.empty()) return;
    s_.rtt_ms_max = *std::max_element(rtt_ms_.begin(), rtt_ms_.end());
    s_.rtt_ms_p50 = QuantileInPlace(rtt_ms_, 0.5);
    s_.rtt_ms_p99 = QuantileInPlace(rtt_ms_, 0.99);
  }

  const TargetSource& source_;
  const CommanderOptions& o_;
  UdpSocket socket_;
  PeerAddress to_;
  bool has_key_;
  AuthKey key_;
  std::unique_ptr<ReferenceMessage> msg_;
  std::vector<std::uint8_t> out_;
  std::vector<std::int64_t> sent_ns_;
  std::vector<double> rtt_ms_;
  int n_points_ = 1;
  std::uint32_t seq_ = 0, last_ack_seq_ = 0;
  bool have_ack_ = false;
  CommanderSummary s_;
};

}  // namespace

CommanderSummary RunCommander(const TargetSource& source, const CommanderOptions& o) {
  if (o.n_act < 1 || o.n_act > kMaxActuators)
    throw std::invalid_argument(fmt::format("--n-act: expected 1..64, got {}", o.n_act));
  if (o.torque && o.n_act % 2 != 0)
    throw std::invalid_argument(fmt::format("--mode torque needs an even --n-act (two muscles per joint), got {}",
                                            o.n_act));
  if (source.channels() != o.n_act)
    throw std::invalid_argument(fmt::format("the targets have {} channels but --n-act is {}", source.channels(),
                                            o.n_act));
  if (!(o.dt > 0 && std::isfinite(o.dt))) throw std::invalid_argument("--dt: expected a spacing > 0 s");
  if (!(o.horizon_s >= 0 && std::isfinite(o.horizon_s))) throw std::invalid_argument("--horizon: expected >= 0 s");
  Commander c(source, o);
  return c.Run();
}

}  // namespace pneuma
