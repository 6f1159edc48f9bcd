#pragma once
// Box-constrained QP  min 0.5 x'Hx + g'x  s.t.  lower <= x <= upper, by the
// projected Newton method of Tassa, Mansard & Todorov (ICRA 2014). Used by the
// box-DDP backward pass on Quu. Allocation-free after Resize().
//
// N is the compile-time dimension (Eigen::Dynamic: sized by Resize); the DDP
// kernel instantiates it at the control dimension of its problem shape so a
// one-input chamber block runs on 1x1 fixed-size arithmetic.
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>

namespace pneuma {

template <int N>
class BoxQpT {
 public:
  using Vector = Eigen::Matrix<double, N, 1>;
  using Matrix = Eigen::Matrix<double, N, N>;

  void Resize(int n);

  /// Solves from the warm start x (clamped first). Returns false when the
  /// free block of H is not positive definite. On success x holds the
  /// solution and free() marks the dimensions not at an active bound.
  bool Solve(const Matrix& H, const Vector& g, const Vector& lower, const Vector& upper, Vector& x);

  /// 1 where free, 0 where clamped at the solution.
  const Vector& free() const { return free_; }
  int n_free() const { return static_cast<int>(free_.sum()); }
  /// Solves H_ff y_f = rhs_f for every column of rhs, zeroing clamped rows:
  /// the feedback gains K = -H_ff^-1 Qux_f of the free dimensions.
  /// Valid after a successful Solve with the same H.
  template <class Rhs>
  void SolveFree(Rhs& rhs_in_out);
  int iterations() const { return iterations_; }

 private:
  // H with clamped rows/columns replaced by the identity: the free block's
  // factorization at a fixed size, so changing the active set never reallocates.
  bool Factorize(const Matrix& H);
  double Value(const Matrix& H, const Vector& g, const Vector& x);

  Matrix h_mod_;
  Eigen::LLT<Matrix> llt_;
  Vector free_, old_free_, grad_, grad_clamped_, search_, xc_, tmp_;
  int iterations_ = 0;
};

using BoxQp = BoxQpT<Eigen::Dynamic>;

namespace box_qp_detail {
constexpr int kMaxIterations = 100;
constexpr double kMinGrad = 1e-10;
constexpr double kMinRelImprove = 1e-12;
constexpr double kStepDecrease = 0.6;
constexpr double kMinStep = 1e-22;
constexpr double kArmijo = 0.1;
}  // namespace box_qp_detail

template <int N>
void BoxQpT<N>::Resize(int n) {
  h_mod_.setZero(n, n);
  // Sized by a factorization in place: Eigen 3.4's LLT(n) leaves m_info
  // uninitialized, so assigning one is UB (UBSan). Fixed sizes need no sizing.
  if constexpr (N == Eigen::Dynamic) llt_.compute(Matrix::Identity(n, n));
  free_.setOnes(n);
  old_free_.setOnes(n);
  grad_.setZero(n);
  grad_clamped_.setZero(n);
  search_.setZero(n);
  xc_.setZero(n);
  tmp_.setZero(n);
}

template <int N>
double BoxQpT<N>::Value(const Matrix& H, const Vector& g, const Vector& x) {
  tmp_.noalias() = H * x;
  return x.dot(g) + 0.5 * x.dot(tmp_);
}

template <int N>
bool BoxQpT<N>::Factorize(const Matrix& H) {
  const int n = static_cast<int>(H.rows());
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) h_mod_(i, j) = (free_[i] > 0 && free_[j] > 0) ? H(i, j) : (i == j ? 1.0 : 0.0);
  if constexpr (N == 1) return h_mod_(0, 0) > 0;  // a scalar is its own factorization
  llt_.compute(h_mod_);
  return llt_.info() == Eigen::Success;
}

template <int N>
bool BoxQpT<N>::Solve(const Matrix& H, const Vector& g, const Vector& lower, const Vector& upper, Vector& x) {
  using namespace box_qp_detail;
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
    tmp_ = x.cwiseProduct(Vector::Ones(n) - free_);
    grad_clamped_.noalias() = H * tmp_;
    grad_clamped_ += g;
    grad_clamped_ = grad_clamped_.cwiseProduct(free_);
    if constexpr (N == 1) search_ = grad_clamped_ / h_mod_(0, 0);
    else search_ = llt_.solve(grad_clamped_);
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

template <int N>
template <class Rhs>
void BoxQpT<N>::SolveFree(Rhs& rhs) {
  if constexpr (N == 1) {
    // One input: the factorization is a scalar (h_mod_ = 1 when clamped), and
    // Eigen's general triangular solve on a row of gains costs more than the gains.
    if (free_[0] == 0) rhs.setZero();
    else rhs *= 1.0 / h_mod_(0, 0);
    return;
  }
  for (int i = 0; i < rhs.rows(); ++i)
    if (free_[i] == 0) rhs.row(i).setZero();
  llt_.solveInPlace(rhs);
  for (int i = 0; i < rhs.rows(); ++i)
    if (free_[i] == 0) rhs.row(i).setZero();
}

}  // namespace pneuma
