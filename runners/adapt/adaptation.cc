#include "pneuma/runners/adapt/adaptation.h"

#include <fmt/format.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <stdexcept>

namespace pneuma {

const char* AdaptOutcomeName(AdaptOutcome o) {
  switch (o) {
    case AdaptOutcome::kAccepted:
      return "accepted";
    case AdaptOutcome::kRejected:
      return "rejected";
    case AdaptOutcome::kReverted:
      return "reverted";
    case AdaptOutcome::kKept:
      return "kept";
  }
  return "?";
}

std::string AdaptSettings::Explain() const {
  if (!(every_s > 0)) return fmt::format("--adapt-every must be > 0 s (got {})", every_s);
  if (!(holdout_s > 0)) return fmt::format("adapt holdout must be > 0 s (got {})", holdout_s);
  if (!(window_s > holdout_s + refit.horizon_s))
    return fmt::format("--adapt-window must exceed the held-out slice plus a prediction horizon ({} s; got {})",
                       holdout_s + refit.horizon_s, window_s);
  if (!(margin >= 0 && margin < 1)) return fmt::format("adapt margin must be in [0, 1) (got {})", margin);
  if (!(revert_margin >= 0)) return fmt::format("adapt revert margin must be >= 0 (got {})", revert_margin);
  if (!(u_max > u_min)) return "adapt command bounds: u_max must exceed u_min";
  if (!(max_drift >= 0)) return fmt::format("adapt max drift must be >= 0 trust radii (got {})", max_drift);
  return "";
}

Adapter::Adapter(AdaptationChannel& channel, std::vector<ParametricParams> initial, AdaptSettings settings)
    : channel_(channel), s_(std::move(settings)), n_act_(static_cast<int>(initial.size())) {
  if (auto why = s_.Explain(); !why.empty()) throw std::invalid_argument(why);
  if (n_act_ < 1 || n_act_ > kMaxActuators) throw std::invalid_argument("adaptation: expected 1..64 actuators");
  s_.min_span_s = std::min(s_.min_span_s, s_.window_s);
  initial_ = initial;
  current_ = initial;
  pending_.assign(initial.size(), Pending{});
}

Adapter::~Adapter() { Stop(); }

void Adapter::Start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] {
    // SCHED_IDLE: the thread runs only on a core nothing else wants, and any
    // waking thread (the planner's workers too) takes the core at once; nice
    // 19 alone let hand-40's two planner threads wait behind a refit. nice 19
    // where SCHED_IDLE is refused.
    sched_param none{};
    if (pthread_setschedparam(pthread_self(), SCHED_IDLE, &none) != 0)
      setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 19);
    while (running_.load()) {
      Poll();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
}

void Adapter::Stop() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
}

AdaptCounts Adapter::counts() const {
  return {refits_.load(), swaps_.load(),   rejections_.load(),
          reverts_.load(), kept_.load(),    samples_.load(), channel_.dropped()};
}

void Adapter::Drain() {
  AdaptSample row;
  while (channel_.Pop(row)) {
    // A repeated STATE (the same plant time) is one row; a new run (time
    // going back, a new HELLO) starts the window afresh.
    if (!window_.empty() && row.t <= window_.back().t) {
      if (row.t < window_.back().t - 1.0) {
        window_.clear();
        scheduled_ = false;
        for (Pending& p : pending_) p.active = false;
      } else {
        continue;
      }
    }
    if (row.n_act != n_act_) continue;
    window_.push_back(row);
    samples_.fetch_add(1);
  }
  while (!window_.empty() && window_.front().t < window_.back().t - s_.window_s) window_.pop_front();
}

void Adapter::Poll() {
  Drain();
  if (window_.empty()) return;
  const double now = window_.back().t;
  if (!scheduled_) {
    next_turn_t_ = window_.front().t + s_.min_span_s;
    scheduled_ = true;
  }
  // Turns spread over the period: one actuator per every_s / n_act.
  const double slot = s_.every_s / n_act_;
  while (now >= next_turn_t_) {
    Turn(next_actuator_, now);
    next_actuator_ = (next_actuator_ + 1) % n_act_;
    next_turn_t_ += slot;
    if (now - next_turn_t_ > s_.every_s) next_turn_t_ = now;  // fell behind (a long pause): do not replay turns
  }
}

void Adapter::Turn(int a, double now) {
  if (CheckRevert(a, now)) return;
  Refit(a, now);
}

double Adapter::TrackingRms(int a, double from, double to) const {
  double sse = 0;
  std::size_t n = 0;
  for (const AdaptSample& r : window_) {
    if (r.t <= from || r.t > to || ((r.bad_mask >> a) & 1u) || !std::isfinite(r.p_des[a])) continue;
    const double e = (r.p_des[a] - r.p[a]) * 1e-3;
    sse += e * e;
    ++n;
  }
  return n ? std::sqrt(sse / static_cast<double>(n)) : std::nan("");
}

bool Adapter::CheckRevert(int a, double now) {
  Pending& p = pending_[static_cast<std::size_t>(a)];
  if (!p.active) return false;
  p.active = false;
  const double span = now - p.t_swap;
  const double before = TrackingRms(a, p.t_swap - (s_.window_s - span), p.t_swap),
               after = TrackingRms(a, p.t_swap, now);
  const bool worse = std::isfinite(before) && std::isfinite(after) && after > before * (1.0 + s_.revert_margin) &&
                     after - before > s_.revert_min_kpa;
  if (!worse) return false;  // it held
  // Tracking worsened: is it the model? Both constant sets predict the samples since the swap.
  const sysid::SysidLog log = WindowLog(a);
  std::size_t first = 0;
  while (first < log.size() && log.t[first] <= p.t_swap) ++first;
  const ParametricParams& now_c = current_[static_cast<std::size_t>(a)];
  const sysid::ParametricRefitSettings& rs = s_.refit;
  const double pred_old = sysid::MultiStepRmsKpa(log, first, log.size(), p.before, rs.horizon_s, rs.stride,
                                                 rs.hold_inputs),
               pred_new = sysid::MultiStepRmsKpa(log, first, log.size(), now_c, rs.horizon_s, rs.stride,
                                                 rs.hold_inputs);
  const bool model_better = std::isfinite(pred_old) && std::isfinite(pred_new) && pred_new < pred_old;
  AdaptCandidate c;
  c.t = now;
  c.actuator = a;
  c.heldout_before_kpa = pred_old;
  c.heldout_after_kpa = pred_new;
  c.condition = c.condition_regularized = c.refit_ms = std::nan("");
  c.tracking_before_kpa = before;
  c.tracking_after_kpa = after;
  const std::string tracking = fmt::format(
      "tracking RMSE {:.3f} kPa over the {:.1f} s since the swap vs {:.3f} kPa over the {:.1f} s before it", after,
      span, before, s_.window_s - span);
  if (model_better) {
    c.outcome = AdaptOutcome::kKept;
    c.params = now_c;
    c.reason = fmt::format("{}; but the new constants predict those samples better ({:.3f} vs {:.3f} kPa): harder "
                           "targets, not a worse model",
                           tracking, pred_new, pred_old);
    kept_.fetch_add(1);
    Record(std::move(c));
    return false;
  }
  current_[static_cast<std::size_t>(a)] = p.before;
  Publish();
  reverts_.fetch_add(1);
  c.outcome = AdaptOutcome::kReverted;
  c.params = p.before;
  c.reason = fmt::format(
      "{}, and the last good constants predict those samples as well or better ({:.3f} vs {:.3f} kPa)", tracking,
      pred_old, pred_new);
  Record(std::move(c));
  return true;
}

sysid::SysidLog Adapter::WindowLog(int a) const {
  sysid::SysidLog log;
  log.source = fmt::format("adaptation window, actuator {}", a);
  log.Reserve(window_.size());
  for (const AdaptSample& r : window_) {
    if ((r.bad_mask >> a) & 1u) continue;  // a gap: no prediction window spans it
    if (!(r.p[a] > 0 && r.p_c > 0 && r.p_r > 0 && std::isfinite(r.u[a]))) continue;
    log.Append(r.t, r.u[a], r.p[a], r.v[a], r.v_dot[a], r.p_c, r.p_r);
  }
  return log;
}

namespace {

double CommandStd(const sysid::SysidLog& L, std::size_t end) {
  double mean = 0;
  for (std::size_t k = 0; k < end; ++k) mean += L.u[k];
  mean /= static_cast<double>(std::max<std::size_t>(1, end));
  double var = 0;
  for (std::size_t k = 0; k < end; ++k) var += (L.u[k] - mean) * (L.u[k] - mean);
  return std::sqrt(var / static_cast<double>(std::max<std::size_t>(1, end)));
}

}  // namespace

void Adapter::Refit(int a, double now) {
  const std::size_t ia = static_cast<std::size_t>(a);
  const sysid::SysidLog log = WindowLog(a);
  std::size_t train_end = 0;
  while (train_end < log.size() && log.t[train_end] < now - s_.holdout_s) ++train_end;
  AdaptCandidate c;
  c.t = now;
  c.actuator = a;
  c.params = current_[ia];
  c.train_rows = train_end;
  c.heldout_rows = log.size() - train_end;
  c.heldout_before_kpa = sysid::MultiStepRmsKpa(log, train_end, log.size(), current_[ia], s_.refit.horizon_s,
                                                s_.refit.stride, s_.refit.hold_inputs);
  c.heldout_after_kpa = std::nan("");
  c.tracking_before_kpa = c.tracking_after_kpa = std::nan("");
  c.refit_ms = std::nan("");
  refits_.fetch_add(1);
  auto reject = [&](std::string why) {
    c.outcome = AdaptOutcome::kRejected;
    c.reason = std::move(why);
    rejections_.fetch_add(1);
    Record(std::move(c));
  };
  if (!std::isfinite(c.heldout_before_kpa)) return reject("no held-out prediction window (gaps or too few rows)");
  sysid::ParametricRefit fit;
  const auto started = std::chrono::steady_clock::now();
  try {
    fit = sysid::RefitParametric(log, 0, train_end, current_[ia], s_.refit);
  } catch (const std::exception& e) {
    return reject(fmt::format("refit failed: {}", e.what()));
  }
  c.refit_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  if (s_.max_drift > 0) {
    sysid::ParametricTrustRegion leash = s_.refit.trust;
    for (double& r : leash.relative) r *= s_.max_drift;
    for (double& r : leash.absolute) r *= s_.max_drift;
    fit.params = sysid::ClampToTrustRegion(fit.params, initial_[ia], leash);
  }
  c.params = fit.params;
  c.condition = fit.condition;
  c.condition_regularized = fit.condition_regularized;
  c.heldout_after_kpa =
      sysid::MultiStepRmsKpa(log, train_end, log.size(), fit.params, s_.refit.horizon_s, s_.refit.stride,
                             s_.refit.hold_inputs);
  const double u_std = CommandStd(log, train_end);
  if (u_std < s_.min_u_std)
    return reject(fmt::format("degenerate: the command's std over the training part is {:.3g} V (< {} V); "
                              "condition {:.3g}",
                              u_std, s_.min_u_std, fit.condition));
  if (!fit.stage.converged && fit.stage.status != "Maximum_Iterations_Exceeded")
    return reject(fmt::format("refit did not converge ({})", fit.stage.status));
  if (const std::string why = fit.params.Explain(s_.u_min, s_.u_max); !why.empty()) return reject("invalid: " + why);
  const double needed = (1.0 - s_.margin) * c.heldout_before_kpa;
  if (!(c.heldout_after_kpa < needed))
    return reject(fmt::format("not better: held-out {:.3f} kPa vs {:.3f} kPa now (needs < {:.3f})",
                              c.heldout_after_kpa, c.heldout_before_kpa, needed));
  pending_[ia] = {true, now, current_[ia]};
  current_[ia] = fit.params;
  Publish();
  swaps_.fetch_add(1);
  c.outcome = AdaptOutcome::kAccepted;
  Record(std::move(c));
}

void Adapter::Record(AdaptCandidate c) {
  history_.push_back(std::move(c));
  if (on_decision_) on_decision_(history_.back());
}

void Adapter::Publish() {
  AdaptedConstants& slot = channel_.constants().WriteSlot();
  slot.n_act = n_act_;
  slot.version = ++version_;
  for (int a = 0; a < n_act_; ++a) slot.c[static_cast<std::size_t>(a)] = current_[static_cast<std::size_t>(a)];
  channel_.constants().Publish();
}

}  // namespace pneuma
