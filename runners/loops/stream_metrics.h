#pragma once
// How a controller follows a streamed target beyond its pressure error
// (docs/reference-channel.md, "What the controller reports"): the latency
// from a target change to the first command computed from it, and, for
// torque streams, the joint torques the measured pressures make.
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "pneuma/common/tracking_error.h"
#include "pneuma/runners/control/streamed_reference.h"

namespace pneuma {

struct StreamTrackingSummary {
  std::uint64_t target_changes = 0;  ///< REFERENCEs that changed the target (kTargetChangePa)
  std::uint64_t changes_reacted = 0; ///< ... whose first reacting command was sent
  double reaction_ms_p50 = 0, reaction_ms_p99 = 0, reaction_ms_max = 0;
  bool torque = false;               ///< torque-mode REFERENCEs were applied
  std::vector<double> torque_rmse_Nm, torque_max_error_Nm;  ///< per joint (torque streams)
  nlohmann::json ToJson() const;
};

class StreamMetrics {
 public:
  /// Sized once: at most `capacity` latencies are kept.
  StreamMetrics(const ReferenceStream& stream, TorqueMapping joint, int n_act, std::size_t capacity);
  /// After each reply: the streamed target its commands were computed
  /// from (ReplyOutcome::reference_stamp) and the wall time it was sent.
  void OnReply(std::uint64_t reference_stamp, std::int64_t now_ns);
  /// Each tick counted by the tracking metrics: measured and desired
  /// pressures [Pa]; a joint with a bad muscle is skipped.
  void OnTick(const double* p, const double* p_des, std::uint64_t bad_mask);
  StreamTrackingSummary Summarize();

 private:
  const ReferenceStream& stream_;
  TorqueMapping joint_;
  std::uint64_t last_reacted_ = 0;
  std::uint64_t reacted_ = 0;
  std::vector<double> reaction_ms_;
  std::vector<TrackingError> torque_error_;  // per joint
};

}  // namespace pneuma
