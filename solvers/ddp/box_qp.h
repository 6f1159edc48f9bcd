#pragma once
// Box-constrained QP  min 0.5 x'Hx + g'x  s.t.  lower <= x <= upper, by the
// projected Newton method of Tassa, Mansard & Todorov (ICRA 2014). Used by the
// box-DDP backward pass on Quu. Allocation-free after Resize().
#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace pneuma {

class BoxQp {
 public:
  void Resize(int n);

  /// Solves from the warm start x (clamped first). Returns false when the
  /// free block of H is not positive definite. On success x holds the
  /// solution and free() marks the dimensions not at an active bound.
  bool Solve(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::VectorXd& lower,
             const Eigen::VectorXd& upper, Eigen::VectorXd& x);

  /// 1 where free, 0 where clamped at the solution.
  const Eigen::VectorXd& free() const { return free_; }
  int n_free() const { return static_cast<int>(free_.sum()); }
  /// Solves H_ff y_f = rhs_f for every column of rhs, zeroing clamped rows:
  /// the feedback gains K = -H_ff^-1 Qux_f of the free dimensions.
  /// Valid after a successful Solve with the same H.
  void SolveFree(Eigen::Ref<Eigen::MatrixXd> rhs_in_out);
  int iterations() const { return iterations_; }

 private:
  // H with clamped rows/columns replaced by the identity: the free block's
  // factorization at a fixed size, so changing the active set never reallocates.
  bool Factorize(const Eigen::MatrixXd& H);
  double Value(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::VectorXd& x);

  Eigen::MatrixXd h_mod_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::VectorXd free_, old_free_, grad_, grad_clamped_, search_, xc_, tmp_;
  int iterations_ = 0;
};

}  // namespace pneuma
