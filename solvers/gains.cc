#include "pneuma/solvers/gains.h"

#include <algorithm>

#include "pneuma/problems/ocp.h"

namespace pneuma {

void Gains::ResizeDense(int max_n, int nu, int nx) {
  nx_ = nx;
  col0_.assign(nu, 0);
  cols_.assign(nu, nx);
  Allocate(max_n);
}

void Gains::Resize(int max_n, const Problem& p) {
  if (!p.separable()) return ResizeDense(max_n, p.nu(), p.nx());
  nx_ = p.nx();
  col0_.clear();
  cols_.clear();
  int x0 = 0;
  for (const Problem& b : p.blocks) {
    for (int i = 0; i < b.nu(); ++i) {
      col0_.push_back(x0);
      cols_.push_back(b.nx());
    }
    x0 += b.nx();
  }
  Allocate(max_n);
}

void Gains::ResizeLike(const Gains& other) {
  nx_ = other.nx_;
  col0_ = other.col0_;
  cols_ = other.cols_;
  Allocate(other.max_n_);
}

void Gains::Allocate(int max_n) {
  max_n_ = max_n;
  offset_.assign(col0_.size(), 0);
  nnz_ = 0;
  for (size_t i = 0; i < col0_.size(); ++i) {
    offset_[i] = nnz_;
    nnz_ += cols_[i];
  }
  values_.assign(static_cast<size_t>(max_n) * nnz_, 0.0);
}

double Gains::At(int k, int i, int j) const {
  const int c = j - col0_[i];
  return (c >= 0 && c < cols_[i]) ? Ptr(k, i)[c] : 0.0;
}

void Gains::SetZero(int n) {
  std::fill(values_.begin(), values_.begin() + static_cast<long>(n) * nnz_, 0.0);
}

void Gains::CopyStages(const Gains& from, int n) {
  std::copy(from.values_.begin(), from.values_.begin() + static_cast<long>(n) * nnz_, values_.begin());
}

}  // namespace pneuma
