#pragma once
// The targets a commander streams over the reference channel
// (docs/reference-channel.md), as pressures per actuator over plant time.
// StreamedTarget is one piecewise-linear target of fixed capacity;
// ReferenceStream is the hand-over from the thread that receives REFERENCEs
// to the planner and the reply thread: the writer splices into its own copy
// and publishes it through lock-free triple buffers, so no reader ever waits
// and nothing allocates once constructed.
#include <array>
#include <atomic>
#include <cstdint>
#include <vector>

#include "pneuma/hardware/protocol/wire_protocol.h"
#include "pneuma/models/joint.h"
#include "pneuma/runners/control/triple_buffer.h"

namespace pneuma {

/// Knots a target keeps: one REFERENCE's points, as many kept from earlier
/// ones (the prefix before its t_start), and the seam between them.
inline constexpr int kMaxTargetKnots = 2 * kMaxReferencePoints + 2;
/// Knots older than the plant time by more than this are trimmed at each
/// splice; the planner may still sample a slightly older plan start [s].
inline constexpr double kTargetKeepBehindS = 1.0;

/// Pressure targets [Pa] of `channels` actuators: linear between knots,
/// the first knot's value before it, the last one's held after it.
class StreamedTarget {
 public:
  /// Sizes the storage once (channels 1..64).
  void Resize(int channels);
  int channels() const { return channels_; }
  int knots() const { return knots_; }
  bool active() const { return knots_ > 0; }
  /// Target of channel c at plant time t [Pa]; NaN when not active.
  double At(int c, double t) const;
  /// Copies another target's knots (same channels); no allocation.
  void CopyFrom(const StreamedTarget& other);
  /// The largest |points - At| over the n points from t_start (spacing dt,
  /// point-major) that fall within this target's knots: how far a new
  /// REFERENCE moves what the controller was told. 0 when none overlaps or
  /// this target is not active.
  double MaxDifference(double t_start, double dt, int n, const double* points) const;

  // Writer side (ReferenceStream): the new target is `old` for t < t_start
  // (knots from the last one at or before t_keep_from on) and then the
  // n points of `points` (pressures, point-major) from t_start on.
  // Returns false when the kept prefix had to be cut to fit.
  bool Splice(const StreamedTarget& old, double t_keep_from, double t_start, double dt, int n,
              const double* points);
  std::uint64_t stamp = 0;  ///< the accepted REFERENCE's number (1, 2, ...); 0: none

 private:
  void Append(double t, const double* values);
  int channels_ = 0;
  int knots_ = 0;
  std::vector<double> t_;       // kMaxTargetKnots
  std::vector<double> values_;  // kMaxTargetKnots * channels, knot-major
};

/// What torque mode needs: the joint geometry (the problem's joint model,
/// config.joint) and the newest STATE's supply and room pressures to clamp to.
struct TorqueMapping {
  double area = JointParams{}.area;  ///< piston area A [m^2]
  double r_p = JointParams{}.r_p;    ///< pulley radius [m]
};

/// Maps one REFERENCE's values to pressures [Pa] into out (n_points * n_act):
/// pressure mode copies; torque mode sets p_2j = p_cc + tau / (2 A r_p) and
/// p_2j+1 = p_cc - tau / (2 A r_p), clamped to [p_r, p_c] when has_state
/// (else to (0, 2e6], the channel's bounds).
void ReferencePressures(const ReferenceMessage& m, const TorqueMapping& joint, bool has_state, double p_r,
                        double p_c, double* out);

/// A REFERENCE that moves the target by more than this somewhere the old
/// target had knots is a target change (an instantaneous change of the
/// future, not the next window of a smooth one): the reaction latency is
/// measured from it. The stream's first REFERENCE starts it and is not one. [Pa]
inline constexpr double kTargetChangePa = 2e3;

/// What the writer recorded of one accepted REFERENCE.
struct AppliedReference {
  std::uint64_t stamp = 0;  ///< its number (StreamedTarget::stamp)
  std::int64_t wall_ns = 0; ///< when it was applied (common/clock.h MonoNs)
  bool change = false;      ///< a target change (kTargetChangePa)
};

class ReferenceStream {
 public:
  /// Sizes every buffer once for n_act actuators.
  ReferenceStream(int n_act, TorqueMapping joint);
  int n_act() const { return n_act_; }

  /// Writer thread: applies an accepted REFERENCE (t_start already
  /// resolved) at plant time t_now; p_r, p_c from the newest STATE when
  /// has_state. Publishes the new target to both readers; records it
  /// (Applied) as applied at wall_ns.
  void Apply(const ReferenceMessage& m, double t_now, bool has_state, double p_r, double p_c,
             std::int64_t wall_ns = 0);
  std::uint64_t applied() const { return applied_; }
  std::uint64_t prefix_cuts() const { return prefix_cuts_; }
  /// Any thread: the record of REFERENCE `stamp`, false once it is older
  /// than the last kAppliedKept (or not applied yet). Lock-free.
  bool Applied(std::uint64_t stamp, AppliedReference* out) const;
  /// Any thread: a torque-mode REFERENCE has been applied.
  bool torque_seen() const { return torque_seen_.load(std::memory_order_acquire); }
  /// Any thread: how many applied REFERENCEs were target changes.
  std::uint64_t changes() const { return changes_.load(std::memory_order_acquire); }
  /// Any thread: the stamp of the newest target change (0: none yet). The
  /// planner replans at once when it is newer than its plan's target.
  std::uint64_t last_change() const { return last_change_.load(std::memory_order_acquire); }
  static constexpr std::size_t kAppliedKept = 256;  ///< 12.8 s of REFERENCEs at 20 Hz

  /// The planner thread's view (its only reader): the newest published target.
  const StreamedTarget& ForPlanner() { return planner_.Read(); }
  /// The reply thread's view (its only reader; metrics, the PIDF's Reply).
  const StreamedTarget& ForReplies() { return replies_.Read(); }

 private:
  int n_act_;
  TorqueMapping joint_;
  StreamedTarget current_, next_;     // writer-owned
  std::vector<double> pressures_;     // writer-owned, one REFERENCE's
  TripleBuffer<StreamedTarget> planner_, replies_;
  std::uint64_t applied_ = 0, prefix_cuts_ = 0;
  // The ring of records: the stamp is stored last (release) and read first
  // and last (a seqlock), so a reader never takes a half-written record.
  struct RecordSlot {
    std::atomic<std::uint64_t> stamp{0};
    std::atomic<std::int64_t> wall_ns{0};
    std::atomic<bool> change{false};
  };
  std::array<RecordSlot, kAppliedKept> records_;
  std::atomic<bool> torque_seen_{false};
  std::atomic<std::uint64_t> changes_{0}, last_change_{0};
};

}  // namespace pneuma
