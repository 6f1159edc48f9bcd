#pragma once
// A feedback policy from a solve: u(t, x) = u_ff(t) + scale * K(t) (x - x_nom(t)),
// queried by the real-time reply path. Sized once; Action() never allocates.
#include <Eigen/Core>
#include <vector>

#include "pneuma/problems/ocp.h"
#include "pneuma/solvers/result.h"

namespace pneuma {

class Policy {
 public:
  /// Sizes every buffer for horizons up to max_n, with dense gains.
  void Resize(int max_n, int nx, int nu);
  /// Same, shaped for p: on a separable problem the gains are block-diagonal,
  /// so only each input's own block of states is stored and applied (a 40-block
  /// hand keeps 2 of its 80 columns per input).
  void Resize(int max_n, const Problem& p);
  /// Copies a solve: controls, nominal states and gains (zero when the
  /// backend has none) for the horizon starting at t0 [s] with step dt.
  void Assign(const SolveResult& r, int N, double t0, double dt, uint64_t stamp_ns);

  /// The command at time t [s]. The feed-forward is held over each step (as
  /// the model assumes); the nominal state is interpolated linearly in time.
  /// x may be null (feed-forward only). Returns false when t is past the
  /// horizon (the last command is written) or the policy is empty.
  bool Action(double t, const double* x, double feedback_scale, double* u) const;

  bool valid() const { return N_ > 0; }
  double t0() const { return t0_; }
  double t_end() const { return t0_ + N_ * dt_; }
  uint64_t stamp_ns() const { return stamp_ns_; }  ///< when the state it used was taken
  /// When the planner published it (same clock as stamp_ns): ready - stamp is
  /// the policy lag, state received to policy ready.
  void MarkReady(uint64_t ready_ns) { ready_ns_ = ready_ns; }
  uint64_t ready_ns() const { return ready_ns_; }
  int N() const { return N_; }
  void Clear() { N_ = 0; }
  /// What the caller planned it from besides the state, for its own
  /// bookkeeping (the MPC: the number of the streamed target it tracked).
  void SetSourceTag(uint64_t tag) { source_tag_ = tag; }
  uint64_t source_tag() const { return source_tag_; }

 private:
  int N_ = 0, nx_ = 0, nu_ = 0;
  double t0_ = 0, dt_ = 0;
  uint64_t stamp_ns_ = 0, ready_ns_ = 0, source_tag_ = 0;
  void ResizeBuffers(int max_n);
  std::vector<Eigen::VectorXd> u_, x_;
  Gains K_;
};

}  // namespace pneuma
