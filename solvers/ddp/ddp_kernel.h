#pragma once
// The DDP iteration (see ddp_core.h) as a template on the state and control
// dimensions NX, NU (Eigen::Dynamic: sized at Setup). The same code serves
// every shape; fixed sizes let Eigen unroll the 2x2 products of a chamber
// block instead of dispatching each through its run-time-sized kernels.
// Included by ddp_core.cc only, which instantiates the shapes it dispatches to.
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/StdVector>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "pneuma/solvers/ddp/box_qp.h"
#include "pneuma/solvers/ddp/ddp_core.h"
#include "pneuma/solvers/ddp/termination.h"

namespace pneuma {

namespace ddp_detail {

inline double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// A Ref<MatrixXd>-compatible view of any dense matrix whose memory is
/// column-major: the interfaces (costs, constraints, dynamics) take
/// Ref<MatrixXd>, which cannot bind a fixed 1 x n row vector (stored
/// row-major by Eigen's rule) although its memory is identical.
template <class M>
Eigen::Map<Eigen::MatrixXd> AsMat(M& m) {
  static_assert(!(M::Flags & Eigen::RowMajorBit) || M::RowsAtCompileTime == 1,
                "only column-major or single-row matrices share MatrixXd's layout");
  return Eigen::Map<Eigen::MatrixXd>(m.data(), m.rows(), m.cols());
}

// The convergence tests read the step of the (nearly) unregularized model:
// with mu above this the gains are damped, and a small step or a small
// predicted gain says as much about mu as about the gradient.
constexpr double kMuConverged = 1e-5;
// Line-search steps: alpha = 10^linspace(0, -kLineSearchDecades, steps).
constexpr double kLineSearchDecades = 3.0;
// The rounding test compares a J below this absolutely: relative to a J
// near zero it would ask for gains below the rounding of J's sum.
constexpr double kCostFloor = 1.0;
// The reducible part of J (see ReducibleCost) is taken as at least this share
// of J: at the default tolerance the tests then ask for 1e-13 of J, still
// above the rounding of a few hundred terms' sum.
constexpr double kReducibleFloor = 1e-4;
// The rate of J's decrease taken at most this when estimating what is left
// to gain (see RemainingGain): a stalled or growing decrease counts as slow.
constexpr double kMaxRate = 0.99;

template <class T>
using AlignedVector = std::vector<T, Eigen::aligned_allocator<T>>;

}  // namespace ddp_detail

template <int NX, int NU>
class DdpKernel final : public DdpIteration {
 public:
  using VecX = Eigen::Matrix<double, NX, 1>;
  using VecU = Eigen::Matrix<double, NU, 1>;
  using MatXX = Eigen::Matrix<double, NX, NX>;
  using MatXU = Eigen::Matrix<double, NX, NU>;
  using MatUX = Eigen::Matrix<double, NU, NX>;
  using MatUU = Eigen::Matrix<double, NU, NU>;

  DdpKernel(const Problem& p, int max_n, ControlLimits limits);

  void Run(const Problem& p, const Trajectory* warm_start, const SolverSettings& s, const DdpSettings& ds,
           int max_iterations, double t_start, AugmentedLagrangian* al, SolveResult& r) override;
  double cost() const override { return cost_; }
  bool fixed_size() const override { return NX != Eigen::Dynamic && NU != Eigen::Dynamic; }

 private:
  // A trajectory in the kernel's own storage (fixed-size entries where it can).
  struct Path {
    ddp_detail::AlignedVector<VecX> xs;
    ddp_detail::AlignedVector<VecU> us;
    double cost_only = 0;    ///< J without augmented-Lagrangian terms (what the result reports)
    double first_stage = 0;  ///< the stage-0 term of the rollout's J (x0 fixes its state part)
  };

  // One line search's outcome.
  struct Step {
    bool accepted = false;
    bool differentiated = false;  ///< trial_d_ holds the derivatives along the trial
    double alpha = 0, cost = 0, expected = 0;
  };

  // Derivatives of the dynamics and the cost at every stage of a path.
  struct Derivatives {
    ddp_detail::AlignedVector<MatXX> fx, lxx;
    ddp_detail::AlignedVector<MatXU> fu;
    ddp_detail::AlignedVector<MatUX> lux;
    ddp_detail::AlignedVector<MatUU> luu;
    ddp_detail::AlignedVector<VecX> lx;
    ddp_detail::AlignedVector<VecU> lu;
    void Resize(int max_n, int nx, int nu);
  };

  /// Stage k's derivatives at (x, u) into d; x_next gets F(x, u) (StepDiff returns it).
  void DifferentiateStage(const Problem& p, int k, const VecX& x, const VecU& u, VecX& x_next, Derivatives& d,
                          AugmentedLagrangian* al);
  void DifferentiateTerminal(const Problem& p, const VecX& x, Derivatives& d, AugmentedLagrangian* al);
  void ComputeDerivatives(const Problem& p, AugmentedLagrangian* al);
  /// J of path: rolls xs out from x0, and differentiates along it into d
  /// when d is given (the step then costs no extra Step). Controls: path.us
  /// as they are, or (alpha given) the closed-loop trial controls
  /// traj_.us + alpha k + K (x - traj_.xs), projected, written into path.us.
  double Rollout(const Problem& p, Path& path, Derivatives* d, AugmentedLagrangian* al, const double* alpha = nullptr);
  bool BackwardPass(const Problem& p, double mu);
  /// The line search's trial at step alpha: Rollout of trial_ under the gains.
  double ForwardPass(const Problem& p, double alpha, Derivatives* d, AugmentedLagrangian* al) {
    return Rollout(p, trial_, d, al, &alpha);
  }
  void Project(VecU& u) const { u = u.cwiseMax(u_min_).cwiseMin(u_max_); }

  // The steps of Run.
  /// Bounds, line-search steps, initial guess and its rollout.
  void Begin(const Problem& p, const Trajectory* warm, const DdpSettings& ds, AugmentedLagrangian* al);
  /// Iterations until DecideTermination stops them; returns why.
  DdpStop Iterate(const Problem& p, const SolverSettings& s, const DdpSettings& ds, int max_iterations,
                  double t_start, AugmentedLagrangian* al, SolveResult& r);
  /// BackwardPass, growing mu until Quu is positive definite; false beyond mu_max.
  bool RegularizedBackwardPass(const Problem& p, const DdpSettings& ds);
  void IncreaseMu(const DdpSettings& ds);
  void DecreaseMu(const DdpSettings& ds);
  /// The part of J the controls can still change: J without its first stage
  /// (the state part of l(x0, u0) is fixed by x0 and is most of J when x0 is
  /// far from the reference; leaving out u0's part too only makes the tests
  /// stricter), at least kReducibleFloor of J.
  double ReducibleCost() const;
  /// What J may still gain after an accepted step that gained dcost (from the rate of the last two).
  double RemainingGain(double dcost) const;
  /// The convergence tests on a fresh backward pass (nullptr: none holds).
  const char* ConvergedBeforeStep(const Problem& p, const SolverSettings& s) const;
  /// After a line search without decrease: at the optimum up to rounding?
  const char* ConvergedAtRounding(const SolverSettings& s) const;
  /// When the backward pass failed: every control pressed against a bound?
  const char* ConvergedAtVertex(const Problem& p);
  Step LineSearch(const Problem& p, const DdpSettings& ds, bool differentiate_first, AugmentedLagrangian* al);
  void Accept(const Step& step);
  /// A trace row for the accepted step (the trace's capacity is reserved at Setup).
  void Record(const Problem& p, const Step& step, double dcost, double t_start, AugmentedLagrangian* al,
              SolveResult& r);
  /// Largest path-constraint value along traj_ (0 when all hold).
  double PathViolation(const Problem& p, AugmentedLagrangian& al);
  void WriteResult(const Problem& p, SolveResult& r) const;

  ControlLimits limits_;
  std::unique_ptr<DynamicsData> data_;
  Path traj_, trial_;
  VecU u_min_, u_max_;
  // Derivatives along traj_, and along trial_ when a forward pass filled
  // them (accepting the trial swaps them in: no separate derivative pass).
  Derivatives d_, trial_d_;
  // Gains.
  ddp_detail::AlignedVector<MatUX> K_;
  ddp_detail::AlignedVector<VecU> kff_;
  // Backward-pass scratch.
  VecX Vx_, Qx_, dx_, x_scratch_;
  VecU Qu_, tmp_u_, lower_, upper_, du_;
  MatXX Vxx_, Qxx_, VxxF_, tmp_xx_;
  MatXU VxxU_;
  MatUU Quu_, QuuR_;
  MatUX Qux_, QuxR_, tmp_ux_;
  Eigen::LLT<MatUU> llt_;
  BoxQpT<NU> box_;
  std::vector<double> alphas_;
  double cost_ = 0;
  bool fuse_ = false;  // derivatives on the way of rollouts (StepDiffRollsOutLikeStep)
  double dV1_ = 0, dV2_ = 0;  // expected reduction: -(alpha*dV1 + alpha^2*dV2)
  double mu_ = 0, dmu_ = 1;   // regularization and its adaptive growth factor
  int iterations_ = 0;        // accepted steps in this Run
  double last_dcost_ = 0;     // the previous accepted step's decrease of J (0: none yet)
  double model_s_ = 0, la_s_ = 0;
};

template <int NX, int NU>
DdpKernel<NX, NU>::DdpKernel(const Problem& p, int max_n, ControlLimits limits) : limits_(limits) {
  const int nx = p.nx(), nu = p.nu();
  data_ = p.dynamics->CreateData();
  traj_.xs.assign(max_n + 1, VecX::Zero(nx));
  traj_.us.assign(max_n, VecU::Zero(nu));
  trial_ = traj_;
  u_min_.setZero(nu);
  u_max_.setZero(nu);
  d_.Resize(max_n, nx, nu);
  trial_d_.Resize(max_n, nx, nu);
  K_.assign(max_n, MatUX::Zero(nu, nx));
  kff_.assign(max_n, VecU::Zero(nu));
  Vx_.setZero(nx);
  Qx_.setZero(nx);
  dx_.setZero(nx);
  x_scratch_.setZero(nx);
  Qu_.setZero(nu);
  tmp_u_.setZero(nu);
  lower_.setZero(nu);
  upper_.setZero(nu);
  du_.setZero(nu);
  Vxx_.setZero(nx, nx);
  Qxx_.setZero(nx, nx);
  VxxF_.setZero(nx, nx);
  tmp_xx_.setZero(nx, nx);
  VxxU_.setZero(nx, nu);
  Quu_.setZero(nu, nu);
  QuuR_.setZero(nu, nu);
  Qux_.setZero(nu, nx);
  QuxR_.setZero(nu, nx);
  tmp_ux_.setZero(nu, nx);
  // Sized by a factorization in place: Eigen 3.4's LLT(n) leaves m_info
  // uninitialized, so assigning one is UB (UBSan). Fixed sizes need no sizing.
  if constexpr (NU == Eigen::Dynamic) llt_.compute(MatUU::Identity(nu, nu));
  box_.Resize(nu);
}

template <int NX, int NU>
void DdpKernel<NX, NU>::Derivatives::Resize(int max_n, int nx, int nu) {
  fx.assign(max_n, MatXX::Zero(nx, nx));
  fu.assign(max_n, MatXU::Zero(nx, nu));
  lxx.assign(max_n + 1, MatXX::Zero(nx, nx));
  lux.assign(max_n, MatUX::Zero(nu, nx));
  luu.assign(max_n, MatUU::Zero(nu, nu));
  lx.assign(max_n + 1, VecX::Zero(nx));
  lu.assign(max_n, VecU::Zero(nu));
}

template <int NX, int NU>
void DdpKernel<NX, NU>::DifferentiateStage(const Problem& p, int k, const VecX& x, const VecU& u, VecX& x_next,
                                           Derivatives& d, AugmentedLagrangian* al) {
  using ddp_detail::AsMat;
  const StageView s = p.View(k);
  p.dynamics->StepDiff(s, x, u, x_next, d.fx[k], AsMat(d.fu[k]), *data_);
  p.cost->StageDiff(s, x, u, d.lx[k], d.lu[k], d.lxx[k], AsMat(d.lux[k]), AsMat(d.luu[k]));
  if (al) al->AddDerivatives(p, k, x, u, d.lx[k], d.lu[k], d.lxx[k], AsMat(d.lux[k]), AsMat(d.luu[k]));
}

template <int NX, int NU>
void DdpKernel<NX, NU>::DifferentiateTerminal(const Problem& p, const VecX& x, Derivatives& d, AugmentedLagrangian* al) {
  using ddp_detail::AsMat;
  p.cost->TerminalDiff(p.View(p.N), x, d.lx[p.N], d.lxx[p.N]);
  if (al) al->AddDerivatives(p, p.N, x, tmp_u_, d.lx[p.N], tmp_u_, d.lxx[p.N], AsMat(tmp_ux_), AsMat(QuuR_));
}

template <int NX, int NU>
void DdpKernel<NX, NU>::ComputeDerivatives(const Problem& p, AugmentedLagrangian* al) {
  const double t0 = ddp_detail::Now();
  // StepDiff also returns x_{k+1}; it equals traj_.xs[k+1] (same point), so it goes to scratch.
  for (int k = 0; k < p.N; ++k) DifferentiateStage(p, k, traj_.xs[k], traj_.us[k], x_scratch_, d_, al);
  DifferentiateTerminal(p, traj_.xs[p.N], d_, al);
  model_s_ += ddp_detail::Now() - t0;
}

template <int NX, int NU>
double DdpKernel<NX, NU>::Rollout(const Problem& p, Path& path, Derivatives* d, AugmentedLagrangian* al,
                                  const double* alpha) {
  const double t0 = d ? ddp_detail::Now() : 0.0;
  // The cost and the augmented-Lagrangian terms summed apart: the cost alone
  // in Problem::Evaluate's order, so it is exactly the J the result reports.
  double J = 0, J_al = 0;
  path.xs[0] = p.x0;
  for (int k = 0; k < p.N; ++k) {
    if (alpha) {  // the closed-loop controls need this path's own x_k: stage by stage
      VecU& u = path.us[k];
      u = traj_.us[k];
      u.noalias() += *alpha * kff_[k];
      dx_ = path.xs[k] - traj_.xs[k];
      u.noalias() += K_[k] * dx_;
      Project(u);
    }
    const double l = p.cost->Stage(p.View(k), path.xs[k], path.us[k]);
    const double l_al = al ? al->Value(p, k, path.xs[k], path.us[k]) : 0.0;
    J += l;
    J_al += l_al;
    if (k == 0) path.first_stage = l + l_al;
    if (d) DifferentiateStage(p, k, path.xs[k], path.us[k], path.xs[k + 1], *d, al);
    else p.dynamics->Step(p.View(k), path.xs[k], path.us[k], path.xs[k + 1], *data_);
    if (!path.xs[k + 1].allFinite()) return std::numeric_limits<double>::infinity();
  }
  J += p.cost->Terminal(p.View(p.N), path.xs[p.N]);
  if (al) J_al += al->Value(p, p.N, path.xs[p.N], tmp_u_);
  if (d) {
    DifferentiateTerminal(p, path.xs[p.N], *d, al);
    model_s_ += ddp_detail::Now() - t0;
  }
  path.cost_only = J;
  const double total = J + J_al;
  return std::isfinite(total) ? total : std::numeric_limits<double>::infinity();
}

template <int NX, int NU>
bool DdpKernel<NX, NU>::BackwardPass(const Problem& p, double mu) {
  const double t0 = ddp_detail::Now();
  Vx_ = d_.lx[p.N];
  Vxx_ = d_.lxx[p.N];
  dV1_ = dV2_ = 0;
  for (int k = p.N - 1; k >= 0; --k) {
    const MatXX& A = d_.fx[k];
    const MatXU& B = d_.fu[k];
    Qx_ = d_.lx[k];
    Qx_.noalias() += A.transpose() * Vx_;
    Qu_ = d_.lu[k];
    Qu_.noalias() += B.transpose() * Vx_;
    VxxF_.noalias() = Vxx_ * A;
    VxxU_.noalias() = Vxx_ * B;
    Qxx_ = d_.lxx[k];
    Qxx_.noalias() += A.transpose() * VxxF_;
    Qux_ = d_.lux[k];
    Qux_.noalias() += B.transpose() * VxxF_;
    Quu_ = d_.luu[k];
    Quu_.noalias() += B.transpose() * VxxU_;
    // Regularize Vxx (state-space LM): Quu + mu B'B, Qux + mu B'A.
    QuuR_ = Quu_;
    QuxR_ = Qux_;
    if (mu > 0) {
      QuuR_.noalias() += mu * B.transpose() * B;
      QuxR_.noalias() += mu * B.transpose() * A;
    }
    VecU& kk = kff_[k];
    MatUX& KK = K_[k];
    if (limits_ == ControlLimits::kBoxQp) {
      lower_ = u_min_ - traj_.us[k];
      upper_ = u_max_ - traj_.us[k];
      du_ = kk;  // warm start from the previous iteration's step
      if (!box_.Solve(QuuR_, Qu_, lower_, upper_, du_)) {
        la_s_ += ddp_detail::Now() - t0;
        return false;
      }
      kk = du_;
      KK = -QuxR_;
      box_.SolveFree(KK);
    } else {
      llt_.compute(QuuR_);
      if (llt_.info() != Eigen::Success) {
        la_s_ += ddp_detail::Now() - t0;
        return false;
      }
      if constexpr (NU == 1) {  // scalar Quu: divide (see BoxQpT::SolveFree)
        kk = -Qu_ / QuuR_(0, 0);
        KK = -QuxR_ / QuuR_(0, 0);
      } else {
        kk = -Qu_;
        llt_.solveInPlace(kk);
        KK = -QuxR_;
        llt_.solveInPlace(KK);
      }
    }
    // Expected reduction and the value function (Tassa 2012, eq. 11).
    tmp_u_.noalias() = Quu_ * kk;
    dV1_ += kk.dot(Qu_);
    dV2_ += 0.5 * kk.dot(tmp_u_);
    Vx_ = Qx_;
    Vx_.noalias() += KK.transpose() * tmp_u_;
    Vx_.noalias() += KK.transpose() * Qu_;
    Vx_.noalias() += Qux_.transpose() * kk;
    tmp_ux_.noalias() = Quu_ * KK;
    Vxx_ = Qxx_;
    Vxx_.noalias() += KK.transpose() * tmp_ux_;
    Vxx_.noalias() += KK.transpose() * Qux_;
    Vxx_.noalias() += Qux_.transpose() * KK;
    tmp_xx_ = Vxx_.transpose();
    Vxx_ += tmp_xx_;
    Vxx_ *= 0.5;
  }
  la_s_ += ddp_detail::Now() - t0;
  return true;
}

template <int NX, int NU>
void DdpKernel<NX, NU>::Run(const Problem& p, const Trajectory* warm, const SolverSettings& s, const DdpSettings& ds,
                            int max_iterations, double t_start, AugmentedLagrangian* al, SolveResult& r) {
  Begin(p, warm, ds, al);
  const DdpStop stop = Iterate(p, s, ds, max_iterations, t_start, al, r);
  r.status = stop.status;
  r.message = stop.message;
  WriteResult(p, r);
}

template <int NX, int NU>
void DdpKernel<NX, NU>::Begin(const Problem& p, const Trajectory* warm, const DdpSettings& ds, AugmentedLagrangian* al) {
  model_s_ = la_s_ = 0;
  iterations_ = 0;
  u_min_ = p.u_min;
  u_max_ = p.u_max;
  if (alphas_.size() != static_cast<size_t>(ds.line_search_steps)) {
    alphas_.resize(ds.line_search_steps);
    for (int i = 0; i < ds.line_search_steps; ++i)
      alphas_[i] = std::pow(10.0, -ddp_detail::kLineSearchDecades * i / std::max(1, ds.line_search_steps - 1));
  }
  // Initial guess: the warm start's controls projected onto the bounds.
  for (int k = 0; k < p.N; ++k) {
    if (warm) traj_.us[k] = warm->us[k];
    else traj_.us[k].setZero();
    Project(traj_.us[k]);
    kff_[k].setZero();
    K_[k].setZero();
  }
  // The first backward pass needs the derivatives along this rollout: taken
  // on the way (StepDiff gives x_{k+1} too).
  fuse_ = p.dynamics->StepDiffRollsOutLikeStep();
  cost_ = Rollout(p, traj_, fuse_ ? &d_ : nullptr, al);
}

template <int NX, int NU>
DdpStop DdpKernel<NX, NU>::Iterate(const Problem& p, const SolverSettings& s, const DdpSettings& ds,
                                   int max_iterations, double t_start, AugmentedLagrangian* al, SolveResult& r) {
  DdpChecks start;
  start.non_finite = !std::isfinite(cost_) || !traj_.xs[p.N].allFinite();
  if (start.non_finite) return DecideTermination(start);
  mu_ = ds.mu_init;
  dmu_ = 1.0;
  last_dcost_ = 0;
  bool need_derivatives = !fuse_;  // else the initial rollout took them
  // Where StepDiff rolls out like Step (fuse_): differentiate the first trial
  // of a line search on the way (its derivatives are the next iteration's if
  // it is accepted, as it mostly is) while the last line search accepted its
  // first step; after a rejection, only accepted paths are differentiated.
  bool differentiate_trials = fuse_;
  while (true) {
    if (need_derivatives) {
      ComputeDerivatives(p, al);
      need_derivatives = false;
    }
    DdpChecks before;
    before.regularization_failed = !RegularizedBackwardPass(p, ds);
    before.converged = before.regularization_failed ? ConvergedAtVertex(p) : ConvergedBeforeStep(p, s);
    before.iteration_cap = iterations_ >= max_iterations;
    before.time_up = ddp_detail::Now() - t_start > s.time_limit_s;
    if (const DdpStop stop = DecideTermination(before); stop.stop) return stop;

    // Not when this iteration is the last (the cap stops before using them).
    const Step step = LineSearch(p, ds, differentiate_trials && iterations_ + 1 < max_iterations, al);
    DdpChecks after;
    if (!step.accepted) {
      after.converged = ConvergedAtRounding(s);
      if (!after.converged) {
        IncreaseMu(ds);
        after.no_decrease = mu_ > ds.mu_max;
      }
      if (const DdpStop stop = DecideTermination(after); stop.stop) return stop;
      continue;
    }
    DecreaseMu(ds);
    const double dcost = cost_ - step.cost;
    Accept(step);
    differentiate_trials = fuse_ && step.alpha == alphas_[0];
    need_derivatives = !step.differentiated;
    Record(p, step, dcost, t_start, al, r);
    // Gains stay those of the last pass. At the cap, stop before
    // differentiating the new trajectory: another derivative and backward
    // pass would only refresh the gains. For one iteration per MPC update
    // this halves the work.
    after.converged = RemainingGain(dcost) < s.tolerance * ReducibleCost() ? "relative cost change below tolerance"
                                                                           : nullptr;
    last_dcost_ = dcost;
    after.iteration_cap = iterations_ >= max_iterations;
    if (const DdpStop stop = DecideTermination(after); stop.stop) return stop;
  }
}

template <int NX, int NU>
bool DdpKernel<NX, NU>::RegularizedBackwardPass(const Problem& p, const DdpSettings& ds) {
  // Grow mu until Quu is positive definite (or mu passes mu_max).
  bool ok = BackwardPass(p, mu_);
  while (!ok && mu_ <= ds.mu_max) {
    IncreaseMu(ds);
    ok = BackwardPass(p, mu_);
  }
  return ok;
}

template <int NX, int NU>
void DdpKernel<NX, NU>::IncreaseMu(const DdpSettings& ds) {
  dmu_ = std::max(dmu_ * ds.mu_factor, ds.mu_factor);
  mu_ = std::max(mu_ * dmu_, ds.mu_min);
}

template <int NX, int NU>
void DdpKernel<NX, NU>::DecreaseMu(const DdpSettings& ds) {
  dmu_ = std::min(dmu_ / ds.mu_factor, 1.0 / ds.mu_factor);
  mu_ = (mu_ * dmu_ > ds.mu_min) ? mu_ * dmu_ : 0.0;
}

template <int NX, int NU>
double DdpKernel<NX, NU>::ReducibleCost() const {
  const double reducible = std::abs(cost_ - traj_.first_stage);
  return std::max(reducible, ddp_detail::kReducibleFloor * std::abs(cost_));
}

template <int NX, int NU>
double DdpKernel<NX, NU>::RemainingGain(double dcost) const {
  // J's decreases shrinking by a rate r leave about dcost r / (1 - r) to
  // gain; never less than dcost itself (the test without a rate, as on a
  // run's first step), and with r capped where the decrease stalls or grows.
  if (!(last_dcost_ > 0)) return dcost;
  const double r = std::min(dcost / last_dcost_, ddp_detail::kMaxRate);
  return std::max(dcost, dcost * r / (1 - r));
}

template <int NX, int NU>
const char* DdpKernel<NX, NU>::ConvergedBeforeStep(const Problem& p, const SolverSettings& s) const {
  if (mu_ >= ddp_detail::kMuConverged) return nullptr;
  // Feed-forward gradient norm (Tassa): mean over stages of max |k|/(|u|+1).
  double gnorm = 0;
  for (int k = 0; k < p.N; ++k) gnorm += (kff_[k].array().abs() / (traj_.us[k].array().abs() + 1.0)).maxCoeff();
  if (gnorm / p.N < s.gradient_tolerance) return "feed-forward gradient below tolerance";
  // The model predicts that even the full step gains less than the tolerance
  // of what the controls can still change: the trajectory is optimal to that.
  // Stopping here skips the forward pass that would only confirm it, and the
  // gains are this pass's, on the returned trajectory.
  if (-(dV1_ + dV2_) <= s.tolerance * ReducibleCost()) return "expected reduction below tolerance";
  return nullptr;
}

template <int NX, int NU>
const char* DdpKernel<NX, NU>::ConvergedAtRounding(const SolverSettings& s) const {
  // No step of the line search decreases J while the model predicts less than
  // the tolerance of J (at least kCostFloor): J is at its optimum up to rounding.
  if (-(dV1_ + dV2_) <= s.tolerance * std::max(ddp_detail::kCostFloor, std::abs(cost_)))
    return "no decrease found, expected reduction at the rounding of J";
  return nullptr;
}

template <int NX, int NU>
const char* DdpKernel<NX, NU>::ConvergedAtVertex(const Problem& p) {
  // Without a backward pass there are no gains to judge; but where every
  // control sits at a bound that the gradient of J presses it against, no
  // feasible direction descends and none is free to curve: a strict local
  // minimum whatever Quu is. The gradient by the adjoint recursion
  // lambda_k = lx_k + A_k' lambda_{k+1}, dJ/du_k = lu_k + B_k' lambda_{k+1}.
  Vx_ = d_.lx[p.N];
  for (int k = p.N - 1; k >= 0; --k) {
    Qu_ = d_.lu[k];
    Qu_.noalias() += d_.fu[k].transpose() * Vx_;
    const VecU& u = traj_.us[k];
    for (int i = 0; i < u.size(); ++i) {
      const bool pressed = (u[i] <= u_min_[i] && Qu_[i] > 0) || (u[i] >= u_max_[i] && Qu_[i] < 0);
      if (!pressed) return nullptr;
    }
    Qx_ = d_.lx[k];
    Qx_.noalias() += d_.fx[k].transpose() * Vx_;
    Vx_ = Qx_;
  }
  return "every control held at a bound by the gradient";
}

template <int NX, int NU>
typename DdpKernel<NX, NU>::Step DdpKernel<NX, NU>::LineSearch(const Problem& p, const DdpSettings& ds,
                                                               bool differentiate_first, AugmentedLagrangian* al) {
  Step step;
  for (double a : alphas_) {
    step.differentiated = differentiate_first && a == alphas_[0];
    step.cost = ForwardPass(p, a, step.differentiated ? &trial_d_ : nullptr, al);
    step.expected = -a * (dV1_ + a * dV2_);
    const double actual = cost_ - step.cost;
    const double ratio = step.expected > 0 ? actual / step.expected : (actual > 0 ? 1.0 : -1.0);
    if (std::isfinite(step.cost) && ratio > ds.min_reduction_ratio) {
      step.accepted = true;
      step.alpha = a;
      return step;
    }
  }
  return step;
}

template <int NX, int NU>
void DdpKernel<NX, NU>::Accept(const Step& step) {
  std::swap(traj_, trial_);
  if (step.differentiated) std::swap(d_, trial_d_);
  cost_ = step.cost;
  ++iterations_;
}

template <int NX, int NU>
void DdpKernel<NX, NU>::Record(const Problem& p, const Step& step, double dcost, double t_start,
                               AugmentedLagrangian* al, SolveResult& r) {
  if (r.trace.size() >= r.trace.capacity()) return;  // reserved at Setup: never grows here
  IterationRecord rec;
  rec.iteration = static_cast<int>(r.trace.size()) + 1;
  // J and violation of this iterate as the result reports them: without the
  // augmented-Lagrangian terms, which expected/actual reduction include.
  rec.cost = traj_.cost_only;
  rec.max_violation = al ? PathViolation(p, *al) : 0.0;
  rec.expected_reduction = step.expected;
  rec.actual_reduction = dcost;
  rec.step = step.alpha;
  rec.regularization = mu_;
  rec.wall_time_s = ddp_detail::Now() - t_start;
  r.trace.push_back(rec);
}

template <int NX, int NU>
double DdpKernel<NX, NU>::PathViolation(const Problem& p, AugmentedLagrangian& al) {
  double worst = 0;
  for (int k = 0; k < p.N; ++k) worst = std::max(worst, al.NodeViolation(p, k, traj_.xs[k], traj_.us[k]));
  return std::max(worst, al.NodeViolation(p, p.N, traj_.xs[p.N], tmp_u_));
}

template <int NX, int NU>
void DdpKernel<NX, NU>::WriteResult(const Problem& p, SolveResult& r) const {
  r.iterations += iterations_;
  r.dual_infeasibility = 0;
  r.timings.model_s += model_s_;
  r.timings.linear_algebra_s += la_s_;
  for (int k = 0; k <= p.N; ++k) r.traj.xs[k] = traj_.xs[k];
  for (int k = 0; k < p.N; ++k) {
    r.traj.us[k] = traj_.us[k];
    r.K.SetStage(k, K_[k]);
  }
  r.has_gains = true;
}

}  // namespace pneuma
