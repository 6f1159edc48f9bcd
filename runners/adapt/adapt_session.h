#pragma once
// Adaptation beside a running MPC controller, as `pneuma mpc --adapt` and
// `pneuma experiment adapt` use it: the channel, the adapter thread, the
// summary and the log (docs/adaptation.md).
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "pneuma/problems/problem_config.h"
#include "pneuma/runners/adapt/adaptation.h"
#include "pneuma/runners/control/mpc_controller.h"

namespace pneuma {

struct AdaptOptions {
  double every_s = 5.0;    ///< --adapt-every
  double window_s = 20.0;  ///< --adapt-window
  std::string log;         ///< --adapt-log (empty: none)
  bool force = false;      ///< --force: replace an existing log (and a killed run's log.partial)
};

class AdaptLogWriter;

class AdaptSession {
 public:
  /// Attaches to c (before its planner starts) and, with a log, creates
  /// LOG.partial with its header. Throws std::invalid_argument when the
  /// problem cannot adapt (AdaptRefusal), the options are invalid or the log
  /// exists without force; std::runtime_error when LOG.partial cannot be written.
  AdaptSession(MpcController& c, const ProblemConfig& config, const AdaptOptions& o);
  ~AdaptSession();
  void Start() { adapter_->Start(); }
  void Stop() { adapter_->Stop(); }
  /// Counts, settings and each actuator's final constants (after Stop).
  nlohmann::json SummaryJson() const;
  /// "adapt: N refits, S swaps, R rejections, V reverts ..." (after Stop).
  std::string SummaryLine() const;
  /// Moves the adapt log, streamed to LOG.partial while the run went on,
  /// to LOG, when --adapt-log was given (after Stop). Throws
  /// std::runtime_error naming the path.
  void CommitLog();
  const Adapter& adapter() const { return *adapter_; }

 private:
  MpcController& controller_;
  AdaptOptions o_;
  AdaptSettings settings_;
  std::unique_ptr<AdaptationChannel> channel_;
  std::unique_ptr<AdaptLogWriter> log_;  // before adapter_: outlives the thread that appends to it
  std::unique_ptr<Adapter> adapter_;
};

}  // namespace pneuma
