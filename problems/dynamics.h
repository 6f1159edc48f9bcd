#pragma once
// The discrete map F (and, where a model has one, its continuous form) as
// every solver sees it.
#include <Eigen/Core>
#include <memory>

#include "pneuma/models/actuator_inputs.h"

namespace pneuma {

using ConstVec = Eigen::Ref<const Eigen::VectorXd>;
using Vec = Eigen::Ref<Eigen::VectorXd>;
using Mat = Eigen::Ref<Eigen::MatrixXd>;

/// What a stage's functions may read besides x and u: its node index, the
/// exogenous inputs of its actuators (held over the step) and its reference.
struct StageView {
  int k = 0;                              ///< node index, 0..N
  double t = 0;                           ///< node time t0 + k*dt [s]
  double dt = 0;                          ///< step length [s]
  const ActuatorInputs* exo = nullptr;    ///< n_exo() entries
  const double* ref = nullptr;            ///< n_ref() entries of the cost's reference
};

/// Per-call scratch of a dynamics model (integrator memory etc.). Created once
/// by CreateData(); one per thread.
struct DynamicsData {
  virtual ~DynamicsData() = default;
};

/// Models are const; all mutable per-call state lives in DynamicsData.
/// Call order: Step or StepDiff at a point; StepHessian only after them at the same point is not
/// required (each call is self-contained).
class Dynamics {
 public:
  virtual ~Dynamics() = default;
  virtual int nx() const = 0;
  virtual int nu() const = 0;
  /// Number of ActuatorInputs entries read through StageView::exo.
  virtual int n_exo() const { return 0; }
  virtual std::unique_ptr<DynamicsData> CreateData() const { return std::make_unique<DynamicsData>(); }

  /// x_next = F(x, u) over the step of `s`.
  virtual void Step(const StageView& s, ConstVec x, ConstVec u, Vec x_next, DynamicsData& d) const = 0;
  /// x_next and the Jacobians fx = dF/dx (nx x nx), fu = dF/du (nx x nu).
  virtual void StepDiff(const StageView& s, ConstVec x, ConstVec u, Vec x_next, Mat fx, Mat fu,
                        DynamicsData& d) const = 0;
  /// True when StepDiff's x_next is bit for bit Step's (the same arithmetic,
  /// as forward-mode AD gives): a solver may then roll out with StepDiff and
  /// keep the states as the rollout of F. False (the default) for adaptive
  /// integrators, whose sensitivities change the steps they take.
  virtual bool StepDiffRollsOutLikeStep() const { return false; }
  /// Second derivatives of lambda^T F over z = [x; u]: H is (nx+nu) x (nx+nu).
  virtual bool HasStepHessian() const { return false; }
  virtual void StepHessian(const StageView& s, ConstVec x, ConstVec u, ConstVec lambda, Mat H,
                           DynamicsData& d) const;

  /// Continuous form for collocation: xc = ContinuousState(x) of nxc entries.
  /// States outside it (the valve memory w) evolve as w_{k+1} = u_k and are
  /// handled by the transcription. -1: no continuous form.
  virtual int nxc() const { return -1; }
  /// Index of continuous state i in x.
  virtual int ContinuousIndex(int /*i*/) const { return -1; }
  /// xc_dot = f(xc, u) with the stage's inputs held.
  virtual void Rate(const StageView& s, ConstVec xc, ConstVec u, Vec xc_dot) const;
  /// Jacobians of f: fx (nxc x nxc), fu (nxc x nu).
  virtual void RateDiff(const StageView& s, ConstVec xc, ConstVec u, Vec xc_dot, Mat fx, Mat fu) const;
  /// Second derivatives of lambda^T f over [xc; u].
  virtual void RateHessian(const StageView& s, ConstVec xc, ConstVec u, ConstVec lambda, Mat H) const;
};

}  // namespace pneuma
