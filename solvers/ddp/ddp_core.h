#pragma once
// The DDP iteration shared by iLQG, box-DDP and (inside its outer loop)
// AL-DDP: Gauss-Newton backward pass with Levenberg-Marquardt regularization
// on Vxx (Tassa, Erez & Todorov, IROS 2012), backtracking line search on the
// feed-forward term accepted by the ratio of actual to expected reduction.
// Control limits are either clamped in the forward pass only (iLQG) or handled
// by the box QP in the backward pass (Tassa, Mansard & Todorov, ICRA 2014).
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <vector>

#include "problems/ocp.h"
#include "solvers/ddp/augmented_lagrangian.h"
#include "solvers/ddp/box_qp.h"
#include "solvers/result.h"
#include "solvers/solver.h"

namespace pneuma {

enum class ControlLimits {
  kClampInForwardPass,  ///< iLQG baseline: the backward pass ignores bounds
  kBoxQp,               ///< box-DDP: projected-Newton QP on Quu
};

/// Settings of the DDP iteration itself (units: mu in the units of Vxx).
struct DdpSettings {
  double mu_init = 0.0;      ///< start unregularized: exact Newton steps on LQ problems
  double mu_min = 1e-6;      ///< below this mu snaps to 0
  double mu_max = 1e10;      ///< regularization_limit beyond this
  double mu_factor = 1.6;    ///< growth of the adaptive schedule
  int line_search_steps = 11;    ///< alpha = 10^linspace(0, -3, steps)
  double min_reduction_ratio = 1e-4;  ///< accept when actual/expected > this
};

class DdpCore {
 public:
  void Setup(const Problem& p, int max_n, ControlLimits limits);

  /// Runs DDP iterations from the warm start (or u = 0), both projected onto
  /// the bounds. `al` adds augmented-Lagrangian terms to the cost when set.
  /// `max_iterations` caps this call (AL-DDP runs it per outer iteration).
  /// Writes status, iterations, trace (appends), trajectory and gains into r.
  void Run(const Problem& p, const Trajectory* warm_start, const SolverSettings& s, const DdpSettings& ds,
           int max_iterations, double t_start, AugmentedLagrangian* al, SolveResult& r);

  /// Total (augmented) cost of the current trajectory.
  double cost() const { return cost_; }
  const Trajectory& trajectory() const { return traj_; }

 private:
  double StageCost(const Problem& p, int k, const Eigen::VectorXd& x, const Eigen::VectorXd& u, AugmentedLagrangian* al);
  double TerminalCost(const Problem& p, const Eigen::VectorXd& x, AugmentedLagrangian* al);
  void ComputeDerivatives(const Problem& p, AugmentedLagrangian* al);
  bool BackwardPass(const Problem& p, double mu);
  double ForwardPass(const Problem& p, double alpha, AugmentedLagrangian* al);
  void Project(const Problem& p, Eigen::VectorXd& u, int k) const;

  ControlLimits limits_ = ControlLimits::kBoxQp;
  std::unique_ptr<DynamicsData> data_;
  Trajectory traj_, trial_;
  // Per-stage derivatives and gains.
  std::vector<Eigen::MatrixXd> fx_, fu_, lxx_, lux_, luu_, K_;
  std::vector<Eigen::VectorXd> lx_, lu_, kff_;
  // Backward-pass scratch.
  Eigen::VectorXd Vx_, Qx_, Qu_, tmp_u_, lower_, upper_, du_, dx_;
  Eigen::MatrixXd Vxx_, Qxx_, Quu_, Qux_, QuuR_, QuxR_, VxxF_, VxxU_, tmp_ux_, tmp_xx_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  BoxQp box_;
  std::vector<double> alphas_;
  double cost_ = 0;
  double dV1_ = 0, dV2_ = 0;  // expected reduction: -(alpha*dV1 + alpha^2*dV2)
  double model_s_ = 0, la_s_ = 0;
};

}  // namespace pneuma
