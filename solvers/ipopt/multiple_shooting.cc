#include "pneuma/solvers/ipopt/multiple_shooting.h"

#include <fmt/format.h>

#include <cmath>

namespace pneuma::ipopt {
namespace {
using ConstMap = Eigen::Map<const Eigen::VectorXd>;
}  // namespace

void ShootingTranscription::Layout() {
  const int s = nx_ + nu_;
  n_ = N_ * s;
  m_ = N_ * (nx_ + ng_) + nt_;
  for (int k = 0; k <= N_; ++k) {
    int* cols = node_cols_.data() + static_cast<size_t>(k) * s;
    for (int i = 0; i < nx_; ++i) cols[i] = k >= 1 ? XOffset(k) + i : -1;
    for (int j = 0; j < nu_; ++j) cols[nx_ + j] = k < N_ ? UOffset(k) + j : -1;
  }
  xk_.setZero(nx_);
  xn_.setZero(nx_);
  u_.setZero(nu_);
  fx_.setZero(nx_, nx_);
  fu_.setZero(nx_, nu_);
  h_.setZero(s, s);
}

void ShootingTranscription::NodeState(int k, const double* z, Eigen::VectorXd& x) const {
  if (k == 0) x = p_->x0;
  else x = ConstMap(z + XOffset(k), nx_);
}

void ShootingTranscription::Bounds(double* z_l, double* z_u, double* c_l, double* c_u) const {
  for (int k = 0; k < N_; ++k) {
    for (int j = 0; j < nu_; ++j) {
      z_l[UOffset(k) + j] = p_->u_min[j];
      z_u[UOffset(k) + j] = p_->u_max[j];
    }
    for (int i = 0; i < nx_; ++i) {
      z_l[XOffset(k + 1) + i] = -kNoBound;
      z_u[XOffset(k + 1) + i] = kNoBound;
    }
  }
  for (int r = 0; r < m_; ++r) {
    c_l[r] = -kNoBound;
    c_u[r] = 0.0;
  }
  for (int k = 0; k < N_; ++k)
    for (int i = 0; i < nx_; ++i) c_l[DefectRow(k) + i] = 0.0;
}

void ShootingTranscription::InitialPoint(const Trajectory* warm, double* z) {
  const Problem& p = *p_;
  bool use_xs = warm && static_cast<int>(warm->xs.size()) >= N_ + 1;
  for (int k = 1; use_xs && k <= N_; ++k) use_xs = warm->xs[k].size() == nx_;
  xk_ = p.x0;
  for (int k = 0; k < N_; ++k) {
    if (warm) u_ = warm->us[k];
    else u_.setZero();
    Project(u_);
    Eigen::Map<Eigen::VectorXd>(z + UOffset(k), nu_) = u_;
    if (use_xs) xn_ = warm->xs[k + 1];
    else p.dynamics->Step(p.View(k), xk_, u_, xn_, *data_);
    Eigen::Map<Eigen::VectorXd>(z + XOffset(k + 1), nx_) = xn_;
    xk_ = xn_;
  }
}

void ShootingTranscription::Extract(const double* z, Trajectory& traj) {
  traj.xs[0] = p_->x0;
  for (int k = 0; k < N_; ++k) {
    traj.us[k] = ConstMap(z + UOffset(k), nu_);
    Project(traj.us[k]);
    traj.xs[k + 1] = ConstMap(z + XOffset(k + 1), nx_);
  }
}

bool ShootingTranscription::Defects(const double* z, double* c) {
  const Problem& p = *p_;
  for (int k = 0; k < N_; ++k) {
    NodeState(k, z, xk_);
    p.dynamics->Step(p.View(k), xk_, ConstMap(z + UOffset(k), nu_), xn_, *data_);
    const double* next = z + XOffset(k + 1);
    for (int i = 0; i < nx_; ++i) {
      c[DefectRow(k) + i] = next[i] - xn_[i];
      if (!std::isfinite(c[DefectRow(k) + i])) return false;
    }
  }
  return true;
}

// Rows of stage k: [-fx  -fu  I] over [x_k, u_k, x_{k+1}].
bool ShootingTranscription::WalkDefectJacobian(const double* z, TripletSink& sink) {
  const Problem& p = *p_;
  for (int k = 0; k < N_; ++k) {
    if (sink.numeric()) {
      NodeState(k, z, xk_);
      p.dynamics->StepDiff(p.View(k), xk_, ConstMap(z + UOffset(k), nu_), xn_, fx_, fu_, *data_);
      if (!fx_.allFinite() || !fu_.allFinite()) return false;
    }
    const int* cols = NodeCols(k);
    const int row = DefectRow(k);
    for (int i = 0; i < nx_; ++i) {
      for (int j = 0; j < nx_; ++j)
        if (Coupled(i, j)) sink.Add(row + i, cols[j], -fx_(i, j));
      for (int j = 0; j < nu_; ++j)
        if (Coupled(i, nx_ + j)) sink.Add(row + i, cols[nx_ + j], -fu_(i, j));
      sink.Add(row + i, XOffset(k + 1) + i, 1.0);
    }
  }
  return true;
}

// Ipopt's Lagrangian holds lambda_k^T (x_{k+1} - F): add -d2(lambda_k^T F).
bool ShootingTranscription::WalkDefectHessian(const double* z, const double* lambda, TripletSink& sink) {
  const Problem& p = *p_;
  const int s = nx_ + nu_;
  for (int k = 0; k < N_; ++k) {
    if (sink.numeric()) {
      NodeState(k, z, xk_);
      p.dynamics->StepHessian(p.View(k), xk_, ConstMap(z + UOffset(k), nu_), ConstMap(lambda + DefectRow(k), nx_),
                              h_, *data_);
      if (!h_.allFinite()) return false;
    }
    const int* cols = NodeCols(k);
    for (int a = 0; a < s; ++a)
      for (int b = 0; b < s; ++b)
        if (Coupled(a, b)) sink.Add(cols[a], cols[b], -h_(a, b));
  }
  return true;
}

std::unique_ptr<Solver> IpoptMultipleShooting::Clone() const {
  return std::make_unique<IpoptMultipleShooting>(settings_, ipopt_options());
}

std::unique_ptr<Transcription> IpoptMultipleShooting::MakeTranscription(const Problem&) const {
  return std::make_unique<ShootingTranscription>();
}

std::string IpoptMultipleShooting::WhyNoExactHessian(const Problem& p) const {
  if (!p.dynamics->HasStepHessian()) return "dynamics have no StepHessian";
  for (const auto& c : p.constraints)
    if (!c->IsLinear()) return fmt::format("path constraint {} is nonlinear and has no Hessian", c->name());
  return {};
}

}  // namespace pneuma::ipopt
