#pragma once
// Online model adaptation (docs/adaptation.md): a background thread that
// refits each actuator's parametric constants from the controller's own
// closed-loop samples and publishes them to the planner, behind rails.
//
// Every `every_s / n_act` seconds of plant time one actuator (round robin)
// takes its turn:
//   1. a swap made at its previous turn is checked: when the tracking RMSE
//      since the swap is worse than over the window's samples before it (by
//      revert_margin and revert_min_kpa) and the last good constants predict
//      the samples since the swap at least as well as the new ones, the last
//      good constants return. Tracking alone cannot tell a worse model from
//      harder targets (a run of jumps); the prediction test can;
//   2. otherwise its window (the last window_s) is split into a training
//      part and the newest holdout_s (held out), the constants are refitted
//      on the training part (sysid::RefitParametric: multi-step error,
//      trust region, regularization toward the current constants) and the
//      candidate is published only when it is valid (r(u) > 0 over the
//      command bounds), the command excited the window (std >= min_u_std)
//      and it predicts the held-out slice better by `margin`.
// Each candidate is also held within max_drift trust radii of the problem's
// constants. The thread runs at SCHED_IDLE (nice 19 where refused): a refit
// takes only CPU that neither the reply path nor the planner wants.
#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "pneuma/models/parametric.h"
#include "pneuma/runners/control/adaptation_channel.h"
#include "pneuma/runners/sysid/fit_parametric.h"

namespace pneuma {

struct AdaptSettings {
  double every_s = 5.0;     ///< refit period of each actuator [s]
  double window_s = 20.0;   ///< samples kept per actuator [s]
  double holdout_s = 5.0;   ///< newest part of the window held out for validation [s]
  double min_span_s = 10.0; ///< first refit once the window spans this much [s]
  double margin = 0.05;     ///< a candidate must predict the held-out slice this much better [-]
  /// Tracking RMSE after a swap this much worse than over the window before it: revert [-].
  /// Targets vary from one 5 s span to the next; the "before" span is the
  /// window's whole training part, so one hard stretch of targets does not undo a good swap.
  double revert_margin = 0.20;
  double revert_min_kpa = 0.5;  ///< ... and worse by at least this much [kPa] (noise floor)
  double min_u_std = 0.05;  ///< a training part whose command varies less is degenerate [V]
  double u_min = -5.0, u_max = 5.0;  ///< command bounds r(u) must stay positive over [V]
  /// Total drift: each constant stays within max_drift trust radii (of the
  /// problem's own constants) of the problem's constants, however many swaps
  /// (c7: +-40 %). 0: no bound. hand-40 twice lost a muscle after c7 walked to -49 %.
  double max_drift = 2.0;
  sysid::ParametricRefitSettings refit;
  /// Empty when valid, else what is wrong (names the CLI flag where there is one).
  std::string Explain() const;
};

/// kKept: tracking worsened after a swap, but the new constants predict the
/// samples since the swap better than the last good ones (harder targets,
/// not a worse model): the swap stays.
enum class AdaptOutcome { kAccepted, kRejected, kReverted, kKept };
const char* AdaptOutcomeName(AdaptOutcome o);

/// One candidate (or revert) for the adapt log.
struct AdaptCandidate {
  double t = 0;  ///< plant time of the decision [s]
  int actuator = 0;
  AdaptOutcome outcome = AdaptOutcome::kRejected;
  /// accepted: the published constants; rejected: the candidate; reverted: the restored constants.
  ParametricParams params;
  /// Multi-step RMS of the current constants and of the candidate on the
  /// held-out slice; reverted / kept rows: of the last good and of the new
  /// constants on the samples since the swap (NaN: none).
  double heldout_before_kpa = 0, heldout_after_kpa = 0;
  double tracking_before_kpa = 0, tracking_after_kpa = 0;  ///< reverted rows: tracking RMSE before / after the swap
  double condition = 0, condition_regularized = 0;
  std::size_t train_rows = 0, heldout_rows = 0;
  double refit_ms = 0;  ///< wall time of the refit on the adaptation thread (NaN: no refit)
  std::string reason;  ///< why not (rejected, reverted); empty when accepted
};

struct AdaptCounts {
  uint64_t refits = 0, swaps = 0, rejections = 0, reverts = 0, kept = 0, samples = 0, dropped = 0;
};

class Adapter {
 public:
  /// initial[a]: actuator a's constants now (the planner's). Throws
  /// std::invalid_argument for invalid settings or no actuator.
  Adapter(AdaptationChannel& channel, std::vector<ParametricParams> initial, AdaptSettings settings);
  ~Adapter();
  Adapter(const Adapter&) = delete;
  Adapter& operator=(const Adapter&) = delete;

  /// Drains the channel and runs every turn that is due: the thread's body
  /// (tests call it directly, deterministic).
  void Poll();
  void Start();  ///< the background thread: Poll every 20 ms at SCHED_IDLE
  void Stop();

  /// Called with each decision as it is recorded, on the thread that polls
  /// (the adapt log streams its rows from here). Set before Start.
  void OnDecision(std::function<void(const AdaptCandidate&)> f) { on_decision_ = std::move(f); }

  AdaptCounts counts() const;
  /// Every decision so far (after Stop, or from the thread that polls).
  const std::vector<AdaptCandidate>& history() const { return history_; }
  const ParametricParams& current(int a) const { return current_[static_cast<std::size_t>(a)]; }
  /// Actuator a's constants at the start (the problem's): the anchor of max_drift.
  const ParametricParams& initial(int a) const { return initial_[static_cast<size_t>(a)]; }

 private:
  struct Pending {  // a swap awaiting its tracking check
    bool active = false;
    double t_swap = 0;
    ParametricParams before;
  };
  void Drain();
  void Turn(int a, double now);
  bool CheckRevert(int a, double now);  // true: reverted
  void Refit(int a, double now);
  void Publish();
  void Record(AdaptCandidate c);  // into history_, and to on_decision_
  double TrackingRms(int a, double from, double to) const;  // [kPa], NaN when no rows
  sysid::SysidLog WindowLog(int a) const;

  AdaptationChannel& channel_;
  AdaptSettings s_;
  int n_act_ = 0;
  std::vector<ParametricParams> initial_;  // the problem's constants: the anchor of max_drift
  std::vector<ParametricParams> current_;  // the last good constants of a pending swap: pending_[a].before
  std::vector<Pending> pending_;
  std::deque<AdaptSample> window_;
  double next_turn_t_ = 0;
  bool scheduled_ = false;
  int next_actuator_ = 0;
  uint64_t version_ = 0;
  std::vector<AdaptCandidate> history_;
  std::function<void(const AdaptCandidate&)> on_decision_;
  std::atomic<uint64_t> refits_{0}, swaps_{0}, rejections_{0}, reverts_{0}, kept_{0}, samples_{0};
  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace pneuma
