#pragma once
// Stage and terminal costs with gradients and Hessians.
#include <Eigen/Core>

#include "pneuma/problems/dynamics.h"

namespace pneuma {

/// Derivatives of one stage cost, written in place (sized by the caller).
struct CostDerivatives {
  Eigen::VectorXd lx, lu;
  Eigen::MatrixXd lxx, lux, luu;  ///< lux is nu x nx
  void Resize(int nx, int nu);
};

class Cost {
 public:
  virtual ~Cost() = default;
  /// Number of reference entries read through StageView::ref per node.
  virtual int n_ref() const { return 0; }
  /// l(x, u, k), k < N.
  virtual double Stage(const StageView& s, ConstVec x, ConstVec u) const = 0;
  /// Value, gradient and Hessian of l, every output overwritten in full.
  virtual double StageDiff(const StageView& s, ConstVec x, ConstVec u, Vec lx, Vec lu, Mat lxx, Mat lux,
                           Mat luu) const = 0;
  double StageDiff(const StageView& s, ConstVec x, ConstVec u, CostDerivatives& d) const {
    return StageDiff(s, x, u, d.lx, d.lu, d.lxx, d.lux, d.luu);
  }
  /// l_f(x_N).
  virtual double Terminal(const StageView& s, ConstVec x) const = 0;
  virtual double TerminalDiff(const StageView& s, ConstVec x, Vec lx, Mat lxx) const = 0;
};

}  // namespace pneuma
