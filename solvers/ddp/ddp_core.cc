#include "solvers/ddp/ddp_core.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace pneuma {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

void DdpCore::Setup(const Problem& p, int max_n, ControlLimits limits) {
  limits_ = limits;
  const int nx = p.nx(), nu = p.nu();
  data_ = p.dynamics->CreateData();
  traj_.Resize(max_n, nx, nu);
  trial_.Resize(max_n, nx, nu);
  fx_.assign(max_n, Eigen::MatrixXd::Zero(nx, nx));
  fu_.assign(max_n, Eigen::MatrixXd::Zero(nx, nu));
  lxx_.assign(max_n + 1, Eigen::MatrixXd::Zero(nx, nx));
  lux_.assign(max_n, Eigen::MatrixXd::Zero(nu, nx));
  luu_.assign(max_n, Eigen::MatrixXd::Zero(nu, nu));
  K_.assign(max_n, Eigen::MatrixXd::Zero(nu, nx));
  lx_.assign(max_n + 1, Eigen::VectorXd::Zero(nx));
  lu_.assign(max_n, Eigen::VectorXd::Zero(nu));
  kff_.assign(max_n, Eigen::VectorXd::Zero(nu));
  Vx_.setZero(nx);
  Qx_.setZero(nx);
  Qu_.setZero(nu);
  tmp_u_.setZero(nu);
  lower_.setZero(nu);
  upper_.setZero(nu);
  du_.setZero(nu);
  dx_.setZero(nx);
  Vxx_.setZero(nx, nx);
  Qxx_.setZero(nx, nx);
  Quu_.setZero(nu, nu);
  Qux_.setZero(nu, nx);
  QuuR_.setZero(nu, nu);
  QuxR_.setZero(nu, nx);
  VxxF_.setZero(nx, nx);
  VxxU_.setZero(nx, nu);
  tmp_ux_.setZero(nu, nx);
  tmp_xx_.setZero(nx, nx);
  llt_ = Eigen::LLT<Eigen::MatrixXd>(nu);
  box_.Resize(nu);
}

void DdpCore::Project(const Problem& p, Eigen::VectorXd& u, int) const {
  u = u.cwiseMax(p.u_min).cwiseMin(p.u_max);
}

double DdpCore::StageCost(const Problem& p, int k, const Eigen::VectorXd& x, const Eigen::VectorXd& u,
                          AugmentedLagrangian* al) {
  double l = p.cost->Stage(p.View(k), x, u);
  if (al) l += al->Value(p, k, x, u);
  return l;
}

double DdpCore::TerminalCost(const Problem& p, const Eigen::VectorXd& x, AugmentedLagrangian* al) {
  double l = p.cost->Terminal(p.View(p.N), x);
  if (al) l += al->Value(p, p.N, x, tmp_u_);
  return l;
}

void DdpCore::ComputeDerivatives(const Problem& p, AugmentedLagrangian* al) {
  const double t0 = Now();
  for (int k = 0; k < p.N; ++k) {
    const StageView s = p.View(k);
    // x_{k+1} is recomputed by StepDiff; it equals traj_.xs[k+1] (same point).
    p.dynamics->StepDiff(s, traj_.xs[k], traj_.us[k], trial_.xs[k + 1], fx_[k], fu_[k], *data_);
    p.cost->StageDiff(s, traj_.xs[k], traj_.us[k], lx_[k], lu_[k], lxx_[k], lux_[k], luu_[k]);
    if (al) al->AddDerivatives(p, k, traj_.xs[k], traj_.us[k], lx_[k], lu_[k], lxx_[k], lux_[k], luu_[k]);
  }
  p.cost->TerminalDiff(p.View(p.N), traj_.xs[p.N], lx_[p.N], lxx_[p.N]);
  if (al) al->AddDerivatives(p, p.N, traj_.xs[p.N], tmp_u_, lx_[p.N], tmp_u_, lxx_[p.N], tmp_ux_, QuuR_);
  model_s_ += Now() - t0;
}

bool DdpCore::BackwardPass(const Problem& p, double mu) {
  const double t0 = Now();
  Vx_ = lx_[p.N];
  Vxx_ = lxx_[p.N];
  dV1_ = dV2_ = 0;
  for (int k = p.N - 1; k >= 0; --k) {
    const Eigen::MatrixXd& A = fx_[k];
    const Eigen::MatrixXd& B = fu_[k];
    Qx_ = lx_[k];
    Qx_.noalias() += A.transpose() * Vx_;
    Qu_ = lu_[k];
    Qu_.noalias() += B.transpose() * Vx_;
    VxxF_.noalias() = Vxx_ * A;
    VxxU_.noalias() = Vxx_ * B;
    Qxx_ = lxx_[k];
    Qxx_.noalias() += A.transpose() * VxxF_;
    Qux_ = lux_[k];
    Qux_.noalias() += B.transpose() * VxxF_;
    Quu_ = luu_[k];
    Quu_.noalias() += B.transpose() * VxxU_;
    // Regularize Vxx (state-space LM): Quu + mu B'B, Qux + mu B'A.
    QuuR_ = Quu_;
    QuxR_ = Qux_;
    if (mu > 0) {
      QuuR_.noalias() += mu * B.transpose() * B;
      QuxR_.noalias() += mu * B.transpose() * A;
    }
    Eigen::VectorXd& kk = kff_[k];
    Eigen::MatrixXd& KK = K_[k];
    if (limits_ == ControlLimits::kBoxQp) {
      lower_ = p.u_min - traj_.us[k];
      upper_ = p.u_max - traj_.us[k];
      du_ = kk;  // warm start from the previous iteration's step
      if (!box_.Solve(QuuR_, Qu_, lower_, upper_, du_)) {
        la_s_ += Now() - t0;
        return false;
      }
      kk = du_;
      KK = -QuxR_;
      box_.SolveFree(KK);
    } else {
      llt_.compute(QuuR_);
      if (llt_.info() != Eigen::Success) {
        la_s_ += Now() - t0;
        return false;
      }
      kk = -Qu_;
      llt_.solveInPlace(kk);
      KK = -QuxR_;
      llt_.solveInPlace(KK);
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
  la_s_ += Now() - t0;
  return true;
}

double DdpCore::ForwardPass(const Problem& p, double alpha, AugmentedLagrangian* al) {
  double J = 0;
  trial_.xs[0] = p.x0;
  for (int k = 0; k < p.N; ++k) {
    Eigen::VectorXd& u = trial_.us[k];
    u = traj_.us[k];
    u.noalias() += alpha * kff_[k];
    dx_ = trial_.xs[k] - traj_.xs[k];
    u.noalias() += K_[k] * dx_;
    Project(p, u, k);
    J += StageCost(p, k, trial_.xs[k], u, al);
    p.dynamics->Step(p.View(k), trial_.xs[k], u, trial_.xs[k + 1], *data_);
    if (!trial_.xs[k + 1].allFinite()) return std::numeric_limits<double>::infinity();
  }
  J += TerminalCost(p, trial_.xs[p.N], al);
  return std::isfinite(J) ? J : std::numeric_limits<double>::infinity();
}

void DdpCore::Run(const Problem& p, const Trajectory* warm, const SolverSettings& s, const DdpSettings& ds,
                  int max_iterations, double t_start, AugmentedLagrangian* al, SolveResult& r) {
  const int N = p.N;
  model_s_ = la_s_ = 0;
  traj_.xs.resize(N + 1);
  traj_.us.resize(N);
  trial_.xs.resize(N + 1);
  trial_.us.resize(N);
  if (alphas_.size() != static_cast<size_t>(ds.line_search_steps)) {
    alphas_.resize(ds.line_search_steps);
    for (int i = 0; i < ds.line_search_steps; ++i)
      alphas_[i] = std::pow(10.0, -3.0 * i / std::max(1, ds.line_search_steps - 1));
  }
  // Initial guess: the warm start's controls projected onto the bounds.
  for (int k = 0; k < N; ++k) {
    if (warm) traj_.us[k] = warm->us[k];
    else traj_.us[k].setZero();
    Project(p, traj_.us[k], k);
    kff_[k].setZero();
    K_[k].setZero();
  }
  traj_.xs[0] = p.x0;
  cost_ = 0;
  for (int k = 0; k < N; ++k) {
    cost_ += StageCost(p, k, traj_.xs[k], traj_.us[k], al);
    p.dynamics->Step(p.View(k), traj_.xs[k], traj_.us[k], traj_.xs[k + 1], *data_);
  }
  cost_ += TerminalCost(p, traj_.xs[N], al);

  r.status = SolveStatus::kMaxIterations;
  r.message = "iteration limit reached";
  int iterations = 0;
  if (!std::isfinite(cost_) || !traj_.xs[N].allFinite()) {
    r.status = SolveStatus::kNonFinite;
    r.message = "initial rollout is not finite";
  } else {
    double mu = ds.mu_init, dmu = 1.0;
    bool need_derivatives = true;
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
      if (iterations >= max_iterations) break;
      if (Now() - t_start > s.time_limit_s) {
        r.status = SolveStatus::kTimeLimit;
        r.message = "time limit reached";
        break;
      }
      // Line search on the feed-forward term.
      bool accepted = false;
      double new_cost = cost_, alpha = 0, expected = 0;
      for (double a : alphas_) {
        new_cost = ForwardPass(p, a, al);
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
      cost_ = new_cost;
      ++iterations;
      need_derivatives = true;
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
    }
  }
  r.iterations += iterations;
  r.dual_infeasibility = 0;
  r.timings.model_s += model_s_;
  r.timings.linear_algebra_s += la_s_;
  for (int k = 0; k <= N; ++k) r.traj.xs[k] = traj_.xs[k];
  for (int k = 0; k < N; ++k) {
    r.traj.us[k] = traj_.us[k];
    r.K[k] = K_[k];
  }
  r.has_gains = true;
}

}  // namespace pneuma
