#include "pneuma/runners/control/streamed_reference.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace pneuma {

void StreamedTarget::Resize(int channels) {
  if (channels < 1 || channels > kMaxActuators)
    throw std::invalid_argument("StreamedTarget: channels must be in 1..64, got " + std::to_string(channels));
  channels_ = channels;
  knots_ = 0;
  t_.assign(kMaxTargetKnots, 0.0);
  values_.assign(static_cast<std::size_t>(kMaxTargetKnots) * channels, 0.0);
}

double StreamedTarget::At(int c, double t) const {
  if (knots_ == 0) return std::nan("");
  const auto end = t_.begin() + knots_;
  // The last knot at or before t (of a seam's two knots at one time: the later).
  const auto after = std::upper_bound(t_.begin(), end, t);
  if (after == t_.begin()) return values_[static_cast<std::size_t>(c)];  // before the first knot
  const auto k = static_cast<std::size_t>(after - t_.begin()) - 1;
  const double v0 = values_[k * channels_ + c];
  if (after == end) return v0;  // held after the last
  const double t0 = t_[k], t1 = t_[k + 1];
  const double v1 = values_[(k + 1) * channels_ + c];
  return v0 + (v1 - v0) * (t - t0) / (t1 - t0);
}

void StreamedTarget::CopyFrom(const StreamedTarget& other) {
  knots_ = other.knots_;
  stamp = other.stamp;
  std::copy(other.t_.begin(), other.t_.begin() + knots_, t_.begin());
  std::copy(other.values_.begin(), other.values_.begin() + static_cast<std::ptrdiff_t>(knots_) * channels_,
            values_.begin());
}

double StreamedTarget::MaxDifference(double t_start, double dt, int n, const double* points) const {
  if (knots_ == 0) return 0.0;
  const double first = t_.front(), last = t_[static_cast<std::size_t>(knots_) - 1];
  double worst = 0.0;
  for (int k = 0; k < n; ++k) {
    const double t = t_start + k * dt;
    if (t < first || t > last) continue;
    for (int c = 0; c < channels_; ++c)
      worst = std::max(worst, std::abs(points[static_cast<std::size_t>(k) * channels_ + c] - At(c, t)));
  }
  return worst;
}

void StreamedTarget::Append(double t, const double* values) {
  t_[static_cast<std::size_t>(knots_)] = t;
  std::copy(values, values + channels_, values_.begin() + static_cast<std::ptrdiff_t>(knots_) * channels_);
  ++knots_;
}

bool StreamedTarget::Splice(const StreamedTarget& old, double t_keep_from, double t_start, double dt, int n,
                            const double* points) {
  knots_ = 0;
  bool whole = true;
  if (old.active() && t_start > t_keep_from) {
    // Old knots that still matter before t_start: from the last one at or
    // before t_keep_from (it carries the interpolation into the window).
    const auto end = old.t_.begin() + old.knots_;
    auto first = std::upper_bound(old.t_.begin(), end, t_keep_from);
    if (first != old.t_.begin()) --first;
    const auto last = std::lower_bound(first, end, t_start);  // knots < t_start
    int i0 = static_cast<int>(first - old.t_.begin()), i1 = static_cast<int>(last - old.t_.begin());
    const int room = kMaxTargetKnots - n - 1;
    if (i1 - i0 > room) {
      i1 = i0 + room;  // keep the part nearest now; the seam below bridges the cut
      whole = false;
    }
    for (int i = i0; i < i1; ++i) Append(old.t_[i], old.values_.data() + static_cast<std::size_t>(i) * channels_);
    // The seam: the old target up to t_start, the new one from it on.
    double seam[kMaxActuators];
    for (int c = 0; c < channels_; ++c) seam[c] = old.At(c, t_start);
    Append(t_start, seam);
  }
  for (int k = 0; k < n; ++k) Append(t_start + k * dt, points + static_cast<std::size_t>(k) * channels_);
  return whole;
}

void ReferencePressures(const ReferenceMessage& m, const TorqueMapping& joint, bool has_state, double p_r,
                        double p_c, double* out) {
  const int n_act = m.header.n_act;
  const std::size_t n = static_cast<std::size_t>(m.n_points) * n_act;
  if (m.mode != kReferenceModeTorque) {
    std::copy(m.values.begin(), m.values.begin() + static_cast<std::ptrdiff_t>(n), out);
    return;
  }
  // The joint model's torque is r_p A (p_1 - p_2) (models/joint.h): a
  // difference of tau / (A r_p), split evenly around the co-contraction.
  const double half = 1.0 / (2.0 * joint.area * joint.r_p);
  const double lo = has_state ? p_r : 1.0, hi = has_state ? p_c : 2e6;
  for (std::size_t i = 0; i < n; i += 2) {
    const double tau = m.values[i], p_cc = m.values[i + 1];
    out[i] = std::clamp(p_cc + tau * half, lo, std::max(lo, hi));
    out[i + 1] = std::clamp(p_cc - tau * half, lo, std::max(lo, hi));
  }
}

ReferenceStream::ReferenceStream(int n_act, TorqueMapping joint) : n_act_(n_act), joint_(joint) {
  current_.Resize(n_act);
  next_.Resize(n_act);
  pressures_.assign(static_cast<std::size_t>(kMaxReferencePoints) * n_act, 0.0);
  planner_.ForEach([&](StreamedTarget& t) { t.Resize(n_act); });
  replies_.ForEach([&](StreamedTarget& t) { t.Resize(n_act); });
}

void ReferenceStream::Apply(const ReferenceMessage& m, double t_now, bool has_state, double p_r, double p_c,
                            std::int64_t wall_ns) {
  if (m.header.n_act != n_act_ || m.n_points < 1 || m.n_points > kMaxReferencePoints) return;  // the channel checked
  ReferencePressures(m, joint_, has_state, p_r, p_c, pressures_.data());
  const bool change = current_.MaxDifference(m.t_start, m.dt, m.n_points, pressures_.data()) > kTargetChangePa;
  if (m.mode == kReferenceModeTorque) torque_seen_.store(true, std::memory_order_release);
  if (change) changes_.fetch_add(1, std::memory_order_acq_rel);
  if (!next_.Splice(current_, t_now - kTargetKeepBehindS, m.t_start, m.dt, m.n_points, pressures_.data()))
    ++prefix_cuts_;
  next_.stamp = ++applied_;
  // The record before the targets: a reader that sees the new stamp in a
  // target (through the triple buffers' release) finds its record.
  RecordSlot& slot = records_[applied_ % kAppliedKept];
  slot.stamp.store(0, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  slot.wall_ns.store(wall_ns, std::memory_order_relaxed);
  slot.change.store(change, std::memory_order_relaxed);
  slot.stamp.store(applied_, std::memory_order_release);
  current_.CopyFrom(next_);
  planner_.WriteSlot().CopyFrom(current_);
  planner_.Publish();
  replies_.WriteSlot().CopyFrom(current_);
  replies_.Publish();
  if (change) last_change_.store(applied_, std::memory_order_release);  // after the targets: the planner finds it
}

bool ReferenceStream::Applied(std::uint64_t stamp, AppliedReference* out) const {
  const RecordSlot& slot = records_[stamp % kAppliedKept];
  if (slot.stamp.load(std::memory_order_acquire) != stamp) return false;
  out->stamp = stamp;
  out->wall_ns = slot.wall_ns.load(std::memory_order_relaxed);
  out->change = slot.change.load(std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_acquire);
  return slot.stamp.load(std::memory_order_relaxed) == stamp;  // not overwritten meanwhile
}

}  // namespace pneuma
