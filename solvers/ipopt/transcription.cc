#include "pneuma/solvers/ipopt/transcription.h"

#include <algorithm>
#include <cmath>

namespace pneuma::ipopt {
namespace {

using ConstMap = Eigen::Map<const Eigen::VectorXd>;

bool Finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

}  // namespace

void Transcription::Bind(const Problem& p, bool exact_hessian) {
  p_ = &p;
  N_ = p.N;
  nx_ = p.nx();
  nu_ = p.nu();
  ng_ = nt_ = 0;
  int rows = 1;
  for (const auto& c : p.constraints) {
    ng_ += c->n_stage();
    nt_ += c->n_terminal();
    rows = std::max({rows, c->n_stage(), c->n_terminal()});
  }
  // A separable problem's stacked dynamics and cost are block diagonal in the
  // blocks' (x_b, u_b) slices (the contract of StackBlocks): keep only those entries.
  local_block_.assign(nx_ + nu_, 0);
  if (p.separable()) {
    int xo = 0, uo = 0;
    for (size_t b = 0; b < p.blocks.size(); ++b) {
      for (int i = 0; i < p.blocks[b].nx(); ++i) local_block_[xo + i] = static_cast<int>(b);
      for (int j = 0; j < p.blocks[b].nu(); ++j) local_block_[nx_ + uo + j] = static_cast<int>(b);
      xo += p.blocks[b].nx();
      uo += p.blocks[b].nu();
    }
  }
  x_.setZero(nx_);
  g_.setZero(rows);
  gx_.setZero(rows, nx_);
  gu_.setZero(rows, nu_);
  h_.setZero(nx_ + nu_, nx_ + nu_);
  cd_.Resize(nx_, nu_);
  data_ = p.dynamics->CreateData();
  node_cols_.assign(static_cast<size_t>(N_ + 1) * (nx_ + nu_), -1);
  Layout();

  jac_.BeginStructure(false);
  WalkDefectJacobian(nullptr, jac_);
  WalkPathJacobian(nullptr, jac_);
  jac_.End();
  hess_.BeginStructure(true);
  if (exact_hessian) {
    WalkCostHessian(nullptr, 1.0, hess_);
    WalkDefectHessian(nullptr, nullptr, hess_);
  }
  hess_.End();
  bound_rows_ = p.ConstraintRows();
  bound_exact_ = exact_hessian;
}

bool Transcription::BoundTo(const Problem& p, bool exact_hessian) const {
  return p_ != nullptr && N_ == p.N && nx_ == p.nx() && nu_ == p.nu() && bound_rows_ == p.ConstraintRows() &&
         bound_exact_ == exact_hessian;
}

void Transcription::Project(Eigen::Ref<Eigen::VectorXd> u) const {
  u = u.cwiseMax(p_->u_min).cwiseMin(p_->u_max);
}

bool Transcription::Objective(const double* z, double& f) {
  const Problem& p = *p_;
  double J = 0;
  for (int k = 0; k < N_; ++k) {
    NodeState(k, z, x_);
    J += p.cost->Stage(p.View(k), x_, ConstMap(z + UOffset(k), nu_));
  }
  NodeState(N_, z, x_);
  J += p.cost->Terminal(p.View(N_), x_);
  f = J;
  return std::isfinite(J);
}

bool Transcription::Gradient(const double* z, double* grad) {
  const Problem& p = *p_;
  std::fill(grad, grad + n_, 0.0);
  for (int k = 0; k < N_; ++k) {
    NodeState(k, z, x_);
    p.cost->StageDiff(p.View(k), x_, ConstMap(z + UOffset(k), nu_), cd_);
    const int* cols = NodeCols(k);
    for (int a = 0; a < nx_; ++a)
      if (cols[a] >= 0) grad[cols[a]] += cd_.lx[a];
    for (int j = 0; j < nu_; ++j)
      if (cols[nx_ + j] >= 0) grad[cols[nx_ + j]] += cd_.lu[j];
  }
  NodeState(N_, z, x_);
  p.cost->TerminalDiff(p.View(N_), x_, cd_.lx, cd_.lxx);
  const int* cols = NodeCols(N_);
  for (int a = 0; a < nx_; ++a)
    if (cols[a] >= 0) grad[cols[a]] += cd_.lx[a];
  return Finite(grad, n_);
}

bool Transcription::Constraints(const double* z, double* c) {
  if (!Defects(z, c)) return false;
  const Problem& p = *p_;
  for (int k = 0; k < N_; ++k) {
    NodeState(k, z, x_);
    int row = PathRow(k);
    for (const auto& con : p.constraints) {
      const int ns = con->n_stage();
      if (ns == 0) continue;
      auto g = g_.head(ns);
      con->Stage(p.View(k), x_, ConstMap(z + UOffset(k), nu_), g);
      std::copy(g.data(), g.data() + ns, c + row);
      row += ns;
    }
  }
  NodeState(N_, z, x_);
  int row = TerminalRow();
  for (const auto& con : p.constraints) {
    const int nt = con->n_terminal();
    if (nt == 0) continue;
    auto g = g_.head(nt);
    con->Terminal(p.View(N_), x_, g);
    std::copy(g.data(), g.data() + nt, c + row);
    row += nt;
  }
  return Finite(c, m_);
}

bool Transcription::Jacobian(const double* z, double* values) {
  jac_.BeginValues(values);
  const bool ok = WalkDefectJacobian(z, jac_) && WalkPathJacobian(z, jac_);
  jac_.End();
  return ok && jac_.consistent() && Finite(values, jac_.nnz());
}

bool Transcription::Hessian(const double* z, double obj_factor, const double* lambda, double* values) {
  hess_.BeginValues(values);
  const bool ok = WalkCostHessian(z, obj_factor, hess_) && WalkDefectHessian(z, lambda, hess_);
  hess_.End();
  return ok && hess_.consistent() && Finite(values, hess_.nnz());
}

// Path constraints are dense rows over the node's [x; u] columns (shipped
// constraints touch one or two entries; dense keeps the walk model-agnostic).
bool Transcription::WalkPathJacobian(const double* z, TripletSink& sink) {
  const Problem& p = *p_;
  const bool numeric = sink.numeric();
  for (int k = 0; k <= N_; ++k) {
    const bool terminal = k == N_;
    if (numeric) NodeState(k, z, x_);
    const int* cols = NodeCols(k);
    int row = terminal ? TerminalRow() : PathRow(k);
    for (const auto& con : p.constraints) {
      const int nr = terminal ? con->n_terminal() : con->n_stage();
      if (nr == 0) continue;
      auto g = g_.head(nr);
      auto gx = gx_.topRows(nr);
      auto gu = gu_.topRows(nr);
      if (numeric) {
        if (terminal) con->TerminalDiff(p.View(k), x_, g, gx);
        else con->StageDiff(p.View(k), x_, ConstMap(z + UOffset(k), nu_), g, gx, gu);
      }
      for (int r = 0; r < nr; ++r) {
        for (int a = 0; a < nx_; ++a) sink.Add(row + r, cols[a], gx(r, a));
        if (!terminal)
          for (int j = 0; j < nu_; ++j) sink.Add(row + r, cols[nx_ + j], gu(r, j));
      }
      row += nr;
    }
  }
  return true;
}

// obj_factor * Hessian of the cost, node by node: [lxx lux^T; lux luu] mapped
// through the node's columns (the sink keeps the lower triangle).
bool Transcription::WalkCostHessian(const double* z, double obj_factor, TripletSink& sink) {
  const Problem& p = *p_;
  const bool numeric = sink.numeric();
  const int nz = nx_ + nu_;
  for (int k = 0; k < N_; ++k) {
    if (numeric) {
      NodeState(k, z, x_);
      p.cost->StageDiff(p.View(k), x_, ConstMap(z + UOffset(k), nu_), cd_);
      h_.topLeftCorner(nx_, nx_) = obj_factor * cd_.lxx;
      h_.bottomLeftCorner(nu_, nx_) = obj_factor * cd_.lux;
      h_.topRightCorner(nx_, nu_) = obj_factor * cd_.lux.transpose();
      h_.bottomRightCorner(nu_, nu_) = obj_factor * cd_.luu;
    }
    const int* cols = NodeCols(k);
    for (int a = 0; a < nz; ++a)
      for (int b = 0; b < nz; ++b)
        if (Coupled(a, b)) sink.Add(cols[a], cols[b], h_(a, b));
  }
  if (numeric) {
    NodeState(N_, z, x_);
    p.cost->TerminalDiff(p.View(N_), x_, cd_.lx, cd_.lxx);
  }
  const int* cols = NodeCols(N_);
  for (int a = 0; a < nx_; ++a)
    for (int b = 0; b < nx_; ++b)
      if (Coupled(a, b)) sink.Add(cols[a], cols[b], obj_factor * cd_.lxx(a, b));
  return true;
}

}  // namespace pneuma::ipopt
