#include "pneuma/runners/loops/stream_metrics.h"

#include <algorithm>

#include "pneuma/common/quantile.h"

namespace pneuma {

StreamMetrics::StreamMetrics(const ReferenceStream& stream, TorqueMapping joint, int n_act, std::size_t capacity)
    : stream_(stream), joint_(joint), torque_error_(static_cast<std::size_t>(n_act / 2)) {
  reaction_ms_.reserve(capacity);
}

void StreamMetrics::OnReply(std::uint64_t reference_stamp, std::int64_t now_ns) {
  if (reference_stamp <= last_reacted_) return;
  // Every REFERENCE up to this one is now known to the commands; older
  // records than the ring keeps cannot be read (and were reacted to long ago).
  std::uint64_t from = last_reacted_ + 1;
  if (reference_stamp - last_reacted_ > ReferenceStream::kAppliedKept)
    from = reference_stamp - ReferenceStream::kAppliedKept + 1;
  for (std::uint64_t s = from; s <= reference_stamp; ++s) {
    AppliedReference rec;
    if (!stream_.Applied(s, &rec) || !rec.change) continue;
    ++reacted_;
    if (reaction_ms_.size() < reaction_ms_.capacity())
      reaction_ms_.push_back(static_cast<double>(std::max<std::int64_t>(0, now_ns - rec.wall_ns)) * 1e-6);
  }
  last_reacted_ = reference_stamp;
}

void StreamMetrics::OnTick(const double* p, const double* p_des, std::uint64_t bad_mask) {
  if (!stream_.torque_seen()) return;
  // The joint model's torque from the two muscles' pressures (models/joint.h).
  const double gain = joint_.area * joint_.r_p;
  for (std::size_t j = 0; j < torque_error_.size(); ++j) {
    if ((bad_mask >> (2 * j)) & 3u) continue;
    const double tau = gain * (p[2 * j] - p[2 * j + 1]), tau_des = gain * (p_des[2 * j] - p_des[2 * j + 1]);
    torque_error_[j].Add(tau_des - tau);
  }
}

StreamTrackingSummary StreamMetrics::Summarize() {
  StreamTrackingSummary s;
  s.target_changes = stream_.changes();
  s.changes_reacted = reacted_;
  s.reaction_ms_p50 = QuantileInPlace(reaction_ms_, 0.5);
  s.reaction_ms_p99 = QuantileInPlace(reaction_ms_, 0.99);
  s.reaction_ms_max = reaction_ms_.empty() ? 0 : *std::max_element(reaction_ms_.begin(), reaction_ms_.end());
  s.torque = stream_.torque_seen();
  if (s.torque)
    for (const TrackingError& e : torque_error_) {
      s.torque_rmse_Nm.push_back(e.Rmse());
      s.torque_max_error_Nm.push_back(e.max_abs);
    }
  return s;
}

nlohmann::json StreamTrackingSummary::ToJson() const {
  nlohmann::json j = {{"target_changes", target_changes},
                      {"changes_reacted", changes_reacted},
                      {"reaction_ms", {{"p50", reaction_ms_p50}, {"p99", reaction_ms_p99}, {"max", reaction_ms_max}}}};
  if (torque) {
    j["torque_rmse_Nm"] = torque_rmse_Nm;
    j["torque_max_error_Nm"] = torque_max_error_Nm;
  }
  return j;
}

}  // namespace pneuma
