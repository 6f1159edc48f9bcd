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

  double StageCost(const Problem& p, int k, const VecX& x, const VecU& u, AugmentedLagrangian* al);
  double TerminalCost(const Problem& p, const VecX& x, AugmentedLagrangian* al);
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
double DdpKernel<NX, NU>::StageCost(const Problem& p, int k, const VecX& x, const VecU& u, AugmentedLagrangian* al) {
  double l = p.cost->Stage(p.View(k), x, u);
  if (al) l += al->Value(p, k, x, u);
  return l;
}

template <int NX, int NU>
double DdpKernel<NX, NU>::TerminalCost(const Problem& p, const VecX& x, AugmentedLagrangian* al) {
  double l = p.cost->Terminal(p.View(p.N), x);
  if (al) l += al->Value(p, p.N, x, tmp_u_);
  return l;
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
  double J = 0;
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
    J += StageCost(p, k, path.xs[k], path.us[k], al);
    if (d) DifferentiateStage(p, k, path.xs[k], path.us[k], path.xs[k + 1], *d, al);
    else p.dynamics->Step(p.View(k), path.xs[k], path.us[k], path.xs[k + 1], *data_);
    if (!path.xs[k + 1].allFinite()) return std::numeric_limits<double>::infinity();
  }
  J += TerminalCost(p, path.xs[p.N], al);
  if (d) {
    DifferentiateTerminal(p, path.xs[p.N], *d, al);
    model_s_ += ddp_detail::Now() - t0;
  }
  return std::isfinite(J) ? J : std::numeric_limits<double>::infinity();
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
  using ddp_detail::Now;
  const int N = p.N;
  model_s_ = la_s_ = 0;
  u_min_ = p.u_min;
  u_max_ = p.u_max;
  if (alphas_.size() != static_cast<size_t>(ds.line_search_steps)) {
    alphas_.resize(ds.line_search_steps);
    for (int i = 0; i < ds.line_search_steps; ++i)
      alphas_[i] = std::pow(10.0, -3.0 * i / std::max(1, ds.line_search_steps - 1));
  }
  // Initial guess: the warm start's controls projected onto the bounds.
  for (int k = 0; k < N; ++k) {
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

  r.status = SolveStatus::kMaxIterations;
  r.message = "iteration limit reached";
  int iterations = 0;
  if (!std::isfinite(cost_) || !traj_.xs[N].allFinite()) {
    r.status = SolveStatus::kNonFinite;
    r.message = "initial rollout is not finite";
  } else {
    double mu = ds.mu_init, dmu = 1.0;
    bool need_derivatives = !fuse_;  // else the initial rollout took them
    // Where StepDiff rolls out like Step (fuse_):
    // differentiate the first trial of a line search on the way (its
    // derivatives are the next iteration's if it is accepted, as it mostly
    // is) while the last line search accepted its first step; after a
    // rejection, only accepted paths are differentiated.
    bool differentiate_trials = fuse_;
    auto increase_mu = [&] {
      dmu = std::max(dmu * ds.mu_factor, ds.mu_factor);
      mu = std::max(mu * dmu, ds.mu_min);
    };
    auto decrease_mu = [&] {
      dmu = std::min(dmu / ds.mu_factor, 1.0 / ds.mu_factor);
      mu = (mu * dmu > ds.mu_min) ? mu * dmu : 0.0;
    };
    while (true) {
      if (need_derivatives) {
        ComputeDerivatives(p, al);
        need_derivatives = false;
      }
      // Backward pass; grow mu until Quu is positive definite.
      bool ok = BackwardPass(p, mu);
      while (!ok && mu <= ds.mu_max) {
        increase_mu();
        ok = BackwardPass(p, mu);
      }
      if (!ok) {
        r.status = SolveStatus::kRegularizationLimit;
        r.message = "Quu not positive definite within the regularization limit";
        break;
      }
      // Feed-forward gradient norm (Tassa): mean over stages of max |k|/(|u|+1).
      double gnorm = 0;
      for (int k = 0; k < N; ++k)
        gnorm += (kff_[k].array().abs() / (traj_.us[k].array().abs() + 1.0)).maxCoeff();
      gnorm /= N;
      if (gnorm < s.gradient_tolerance && mu < 1e-5) {
        r.status = SolveStatus::kConverged;
        r.message = "feed-forward gradient below tolerance";
        break;
      }
      // The unregularized quadratic model predicts that even the full step
      // gains less than the tolerance relative to J: the current trajectory
      // is optimal to that. Stopping here skips the forward pass that would
      // only confirm it (a rollout with derivatives no backward pass uses),
      // and the gains are this pass's, on the returned trajectory. Relative
      // without the max(1, J) floor of the step test below: stopping before
      // the step leaves its gain behind, which the floor would let reach
      // 1e-6 of a small J (the step, taken, leaves about its square).
      if (mu < 1e-5 && -(dV1_ + dV2_) <= s.tolerance * std::abs(cost_)) {
        r.status = SolveStatus::kConverged;
        r.message = "expected reduction below tolerance";
        break;
      }
      if (iterations >= max_iterations) break;
      if (Now() - t_start > s.time_limit_s) {
        r.status = SolveStatus::kTimeLimit;
        r.message = "time limit reached";
        break;
      }
      // Line search on the feed-forward term.
      bool accepted = false, differentiated = false;
      double new_cost = cost_, alpha = 0, expected = 0;
      for (double a : alphas_) {
        // Not when this iteration is the last (the cap stops before using them).
        differentiated = differentiate_trials && a == alphas_[0] && iterations + 1 < max_iterations;
        new_cost = ForwardPass(p, a, differentiated ? &trial_d_ : nullptr, al);
        expected = -a * (dV1_ + a * dV2_);
        const double actual = cost_ - new_cost;
        const double ratio = expected > 0 ? actual / expected : (actual > 0 ? 1.0 : -1.0);
        if (std::isfinite(new_cost) && ratio > ds.min_reduction_ratio) {
          accepted = true;
          alpha = a;
          break;
        }
      }
      if (!accepted) {
        // At the optimum up to rounding the model predicts nothing to gain.
        if (-(dV1_ + dV2_) <= s.tolerance * std::max(1.0, std::abs(cost_))) {
          r.status = SolveStatus::kConverged;
          r.message = "expected reduction below tolerance";
          break;
        }
        increase_mu();
        if (mu > ds.mu_max) {
          r.status = SolveStatus::kStepTooSmall;
          r.message = "line search found no decrease";
          break;
        }
        continue;
      }
      decrease_mu();
      const double dcost = cost_ - new_cost;
      std::swap(traj_, trial_);
      differentiate_trials = fuse_ && alpha == alphas_[0];
      if (differentiated) std::swap(d_, trial_d_);
      need_derivatives = !differentiated;
      cost_ = new_cost;
      ++iterations;
      if (r.trace.size() < r.trace.capacity()) {
        IterationRecord rec;
        rec.iteration = static_cast<int>(r.trace.size()) + 1;
        rec.cost = cost_;
        rec.expected_reduction = expected;
        rec.actual_reduction = dcost;
        rec.step = alpha;
        rec.regularization = mu;
        rec.wall_time_s = Now() - t_start;
        r.trace.push_back(rec);
      }
      if (dcost < s.tolerance * std::max(1.0, std::abs(cost_))) {
        // Relative cost change below tolerance; gains stay those of the last pass.
        r.status = SolveStatus::kConverged;
        r.message = "relative cost change below tolerance";
        break;
      }
      // At the cap, stop before differentiating the new trajectory: another
      // derivative and backward pass would only refresh the gains (kept from
      // the last pass, as above). For one iteration per MPC update this halves the work.
      if (iterations >= max_iterations) break;
    }
  }
  r.iterations += iterations;
  r.dual_infeasibility = 0;
  r.timings.model_s += model_s_;
  r.timings.linear_algebra_s += la_s_;
  for (int k = 0; k <= N; ++k) r.traj.xs[k] = traj_.xs[k];
  for (int k = 0; k < N; ++k) {
    r.traj.us[k] = traj_.us[k];
    r.K.SetStage(k, K_[k]);
  }
  r.has_gains = true;
}

}  // namespace pneuma
