#pragma once
// The commander (docs/reference-channel.md): a high-level controller's side
// of the reference channel, behind `pneuma command`. A TargetSource says
// what each channel should be at a time; the commander sends windows of it
// as REFERENCEs at its own rate and follows the run's clock through the ACKs.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace pneuma {

/// Values of every channel over time: pressures [Pa] (pressure mode) or,
/// per joint, torque [N m] then co-contraction pressure [Pa] (torque mode).
class TargetSource {
 public:
  virtual ~TargetSource() = default;
  virtual int channels() const = 0;
  /// The channels at time t [s, from the start of the playback], as known at
  /// time `now` (a jump generator's future changes at once at a jump).
  virtual void At(double t, double now, double* values) const = 0;
};

/// `t, ch0, ch1, ...` rows: an optional header line (first field not a
/// number), then every row the same columns, finite numbers, t >= 0 and
/// strictly increasing. Linear between rows, held before the first and
/// after the last. Throws std::invalid_argument "FILE:LINE: ..." otherwise.
std::unique_ptr<TargetSource> ParseTargetCsv(const std::string& text, const std::string& file);
/// ParseTargetCsv of a file (missing or unreadable: std::invalid_argument).
std::unique_ptr<TargetSource> LoadTargetCsv(const std::string& path);

/// Generators: "step" (a new level uniform in [low, high] every period s),
/// "sine" (between low and high, one cycle per period s) and "jump" (a sine
/// of amplitude (high - low) / 4 whose offset and phase change at random
/// instants, mean gap period s: the whole future sequence changes at once)
/// and "gesture" (every channel a sine of that amplitude around its own
/// level, phases spread across the channels; at random instants shared by
/// all channels, mean gap period s, every level and the phase change at once).
/// Torque mode: the generator drives each joint's torque; its p_cc is p_cc.
struct GeneratorSpec {
  std::string kind = "step";
  double low = 2e5, high = 5e5;  ///< pressure mode [Pa]; torque mode [N m]
  double period = 1.0;           ///< [s]
  double p_cc = 3e5;             ///< torque mode: co-contraction pressure [Pa]
  std::uint64_t seed = 1;
};
/// Throws std::invalid_argument naming the option that is wrong.
std::unique_ptr<TargetSource> MakeGenerator(const GeneratorSpec& spec, int n_act, bool torque);

struct CommanderOptions {
  std::string to;                 ///< the controller's --reference, udp://HOST:PORT
  std::string bind = "udp://127.0.0.1:0";
  std::string key_file;           ///< empty: no authentication
  int n_act = 1;
  bool torque = false;            ///< mode 2 (needs an even n_act)
  double rate_hz = 20;            ///< REFERENCEs per second
  double duration_s = 10;         ///< wall time [s]
  double horizon_s = 0.5;         ///< future each REFERENCE carries [s]
  double dt = 0.01;               ///< spacing of its points [s]
  const std::atomic<bool>* stop = nullptr;
};

struct CommanderSummary {
  std::uint64_t sent = 0, acked = 0, repeated_acks = 0, unanswered = 0;
  std::uint64_t faults[7] = {};   ///< by code [1..6], [0] other
  std::string first_fault;        ///< the first FAULT's reason
  double rtt_ms_p50 = 0, rtt_ms_p99 = 0, rtt_ms_max = 0;  ///< REFERENCE -> its ACK
  double t_plant_first = -1, t_plant_last = -1;           ///< from the ACKs [s]
  bool shutdown = false;          ///< the controller sent FAULT 6 (streaming went on)
  nlohmann::json ToJson() const;
};

/// Plays `source` to the controller until the duration ends or stop is set
/// (a FAULT 6 is counted; a restarted controller picks the stream up).
/// Throws std::invalid_argument for bad options.
CommanderSummary RunCommander(const TargetSource& source, const CommanderOptions& options);

}  // namespace pneuma
