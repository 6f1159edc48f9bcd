#pragma once
// Feedback gains K_k (nu x nx) per stage, stored row by row over each row's
// nonzero column range. A dense problem keeps whole rows; a separable
// problem's gains are block-diagonal, so input i keeps only its own block's
// states (2 of the hand's 80). The block path, the policy and the reply path
// then copy and apply kilobytes, not the dense stack's megabytes.
#include <Eigen/Core>
#include <vector>

namespace pneuma {

struct Problem;

class Gains {
 public:
  /// Whole rows: K_k is nu x nx.
  void ResizeDense(int max_n, int nu, int nx);
  /// The pattern of p: block-diagonal over p.blocks when separable, else dense.
  void Resize(int max_n, const Problem& p);
  /// The same pattern and capacity as other (values zero).
  void ResizeLike(const Gains& other);

  int nu() const { return static_cast<int>(col0_.size()); }
  int nx() const { return nx_; }
  int max_n() const { return max_n_; }
  /// First state column and number of columns stored for input row i.
  int col0(int i) const { return col0_[i]; }
  int cols(int i) const { return cols_[i]; }

  /// Row i of stage k over its stored columns col0(i) .. col0(i) + cols(i) - 1.
  Eigen::Map<Eigen::RowVectorXd> Row(int k, int i) { return {Ptr(k, i), cols_[i]}; }
  Eigen::Map<const Eigen::RowVectorXd> Row(int k, int i) const { return {Ptr(k, i), cols_[i]}; }
  /// Writes a dense K (nu x nx, any storage) into stage k: the stored entries only.
  template <class M>
  void SetStage(int k, const M& K) {
    for (int i = 0; i < nu(); ++i)
      for (int j = 0; j < cols_[i]; ++j) Ptr(k, i)[j] = K(i, col0_[i] + j);
  }
  /// K_k(i, j); zero outside the stored pattern.
  double At(int k, int i, int j) const;
  /// Same rows and column ranges.
  bool SamePattern(const Gains& o) const { return nx_ == o.nx_ && col0_ == o.col0_ && cols_ == o.cols_; }
  /// Zeroes stages 0..n-1.
  void SetZero(int n);
  /// Copies stages 0..n-1 from a gains object of the same pattern.
  void CopyStages(const Gains& from, int n);

 private:
  double* Ptr(int k, int i) { return values_.data() + static_cast<size_t>(k) * nnz_ + offset_[i]; }
  const double* Ptr(int k, int i) const { return values_.data() + static_cast<size_t>(k) * nnz_ + offset_[i]; }
  void Allocate(int max_n);

  int nx_ = 0, max_n_ = 0, nnz_ = 0;
  std::vector<int> col0_, cols_, offset_;
  std::vector<double> values_;
};

}  // namespace pneuma
