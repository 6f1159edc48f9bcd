#pragma once
// Path constraints g(x, u, k) <= 0 with Jacobians.
#include <Eigen/Core>
#include <string>

#include "pneuma/problems/dynamics.h"

namespace pneuma {

class PathConstraint {
 public:
  virtual ~PathConstraint() = default;
  virtual std::string name() const = 0;
  /// Number of rows of g at a stage node (k < N).
  virtual int n_stage() const = 0;
  /// Number of rows at the terminal node (state-only rows; 0 if none).
  virtual int n_terminal() const { return 0; }
  /// True when g is affine in (x, u): its Hessian is zero.
  virtual bool IsLinear() const { return true; }
  virtual void Stage(const StageView& s, ConstVec x, ConstVec u, Vec g) const = 0;
  /// g and its Jacobians gx (n x nx), gu (n x nu), overwritten in full.
  virtual void StageDiff(const StageView& s, ConstVec x, ConstVec u, Vec g, Mat gx, Mat gu) const = 0;
  virtual void Terminal(const StageView& /*s*/, ConstVec /*x*/, Vec /*g*/) const {}
  virtual void TerminalDiff(const StageView& /*s*/, ConstVec /*x*/, Vec /*g*/, Mat /*gx*/) const {}
};

}  // namespace pneuma
