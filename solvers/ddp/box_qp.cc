#include "solvers/ddp/box_qp.h"

#include <cmath>

namespace pneuma {
namespace {
constexpr int kMaxIterations = 100;
constexpr double kMinGrad = 1e-10;
constexpr double kMinRelImprove = 1e-12;
constexpr double kStepDecrease = 0.6;
constexpr double kMinStep = 1e-22;
constexpr double kArmijo = 0.1;
}  // namespace

void BoxQp::Resize(int n) {
  h_mod_.setZero(n, n);
  llt_ = Eigen::LLT<Eigen::MatrixXd>(n);
  free_.setOnes(n);
  old_free_.setOnes(n);
  grad_.setZero(n);
  grad_clamped_.setZero(n);
  search_.setZero(n);
  xc_.setZero(n);
  tmp_.setZero(n);
}

double BoxQp::Value(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::VectorXd& x) {
  tmp_.noalias() = H * x;
  return x.dot(g) + 0.5 * x.dot(tmp_);
}

bool BoxQp::Factorize(const Eigen::MatrixXd& H) {
  const int n = static_cast<int>(H.rows());
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      h_mod_(i, j) = (free_[i] > 0 && free_[j] > 0) ? H(i, j) : (i == j ? 1.0 : 0.0);
  llt_.compute(h_mod_);
  return llt_.info() == Eigen::Success;
}

bool BoxQp::Solve(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::VectorXd& lower,
                  const Eigen::VectorXd& upper, Eigen::VectorXd& x) {
  const int n = static_cast<int>(g.size());
  x = x.cwiseMax(lower).cwiseMin(upper);
  double value = Value(H, g, x);
  double old_value = 0;
  iterations_ = 0;
  bool factorized = false;
  for (int iter = 0; iter < kMaxIterations; ++iter) {
    iterations_ = iter + 1;
    if (iter > 0 && (old_value - value) < kMinRelImprove * std::abs(old_value)) break;
    old_value = value;
    grad_.noalias() = H * x;
    grad_ += g;
    int n_free = 0;
    for (int i = 0; i < n; ++i) {
      const bool clamped = (x[i] <= lower[i] && grad_[i] > 0) || (x[i] >= upper[i] && grad_[i] < 0);
      free_[i] = clamped ? 0.0 : 1.0;
      n_free += clamped ? 0 : 1;
    }
    if (n_free == 0) {
      factorized = false;
      break;
    }
    if (!factorized || free_ != old_free_) {
      if (!Factorize(H)) return false;
      factorized = true;
      old_free_ = free_;
    }
    double gnorm2 = 0;
    for (int i = 0; i < n; ++i) gnorm2 += free_[i] * grad_[i] * grad_[i];
    if (std::sqrt(gnorm2) < kMinGrad) break;
    // Newton step on the free dimensions with the clamped ones held.
    tmp_ = x.cwiseProduct(Eigen::VectorXd::Ones(n) - free_);
    grad_clamped_.noalias() = H * tmp_;
    grad_clamped_ += g;
    grad_clamped_ = grad_clamped_.cwiseProduct(free_);
    search_ = llt_.solve(grad_clamped_);
    search_ = (-search_ - x).cwiseProduct(free_);
    const double sdotg = search_.dot(grad_);
    if (sdotg >= 0) break;  // no descent direction left
    double step = 1.0;
    xc_ = (x + step * search_).cwiseMax(lower).cwiseMin(upper);
    double vc = Value(H, g, xc_);
    while ((vc - value) / (step * sdotg) < kArmijo) {
      step *= kStepDecrease;
      if (step < kMinStep) break;
      xc_ = (x + step * search_).cwiseMax(lower).cwiseMin(upper);
      vc = Value(H, g, xc_);
    }
    if (step < kMinStep) break;
    x = xc_;
    value = vc;
  }
  // Final active set and its factorization, for the gains.
  grad_.noalias() = H * x;
  grad_ += g;
  for (int i = 0; i < n; ++i) {
    const bool clamped = (x[i] <= lower[i] && grad_[i] > 0) || (x[i] >= upper[i] && grad_[i] < 0);
    free_[i] = clamped ? 0.0 : 1.0;
  }
  return Factorize(H);
}

void BoxQp::SolveFree(Eigen::Ref<Eigen::MatrixXd> rhs) {
  for (int i = 0; i < rhs.rows(); ++i)
    if (free_[i] == 0) rhs.row(i).setZero();
  llt_.solveInPlace(rhs);
  for (int i = 0; i < rhs.rows(); ++i)
    if (free_[i] == 0) rhs.row(i).setZero();
}

}  // namespace pneuma
