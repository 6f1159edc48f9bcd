#pragma once
// Augmented-Lagrangian terms for path constraints g(x, u) <= 0 (PHR form):
//   phi(g; lambda, rho) = (1 / 2 rho) * (max(0, lambda + rho g)^2 - lambda^2)
// added to the stage and terminal costs; its Gauss-Newton Hessian is exact for
// the (affine) shipped constraints. Multipliers and the penalty live here; the
// schedule that updates them is the AL-DDP outer loop.
#include <Eigen/Core>
#include <vector>

#include "pneuma/problems/ocp.h"

namespace pneuma {

class AugmentedLagrangian {
 public:
  void Setup(const Problem& p, int max_n);
  void Reset(double rho);

  double rho() const { return rho_; }
  void set_rho(double rho) { rho_ = rho; }

  /// phi summed over the constraint rows of stage k (k < N) or the terminal node (k == N).
  double Value(const Problem& p, int k, ConstVec x, ConstVec u);
  /// Adds phi's gradient and Gauss-Newton Hessian to the cost derivatives.
  void AddDerivatives(const Problem& p, int k, ConstVec x, ConstVec u, Vec lx, Vec lu, Mat lxx, Mat lux, Mat luu);
  /// lambda <- max(0, lambda + rho g) along the trajectory; returns the max violation.
  double UpdateMultipliers(const Problem& p, const Trajectory& traj);
  /// Largest constraint value at node k (k == N: the terminal rows; u unused), at least 0.
  double NodeViolation(const Problem& p, int k, ConstVec x, ConstVec u);
  /// Max constraint violation along the trajectory (path constraints only).
  double MaxViolation(const Problem& p, const Trajectory& traj);

 private:
  // Row block of constraint c at node k in lambda_[k].
  std::vector<Eigen::VectorXd> lambda_;  // per node, all constraints' rows stacked
  std::vector<int> offsets_stage_, offsets_terminal_;
  Eigen::VectorXd g_;
  Eigen::MatrixXd gx_, gu_;
  Eigen::VectorXd w_;  // active weights
  double rho_ = 1.0;
};

}  // namespace pneuma
