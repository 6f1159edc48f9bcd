#include "pneuma/solvers/ddp/augmented_lagrangian.h"

#include <algorithm>

namespace pneuma {

void AugmentedLagrangian::Setup(const Problem& p, int max_n) {
  offsets_stage_ = {0};
  offsets_terminal_ = {0};
  int rows = 1;
  for (const auto& c : p.constraints) {
    offsets_stage_.push_back(offsets_stage_.back() + c->n_stage());
    offsets_terminal_.push_back(offsets_terminal_.back() + c->n_terminal());
    rows = std::max({rows, c->n_stage(), c->n_terminal()});
  }
  lambda_.assign(max_n + 1, Eigen::VectorXd());
  for (int k = 0; k < max_n; ++k) lambda_[k].setZero(offsets_stage_.back());
  lambda_[max_n].setZero(std::max(offsets_terminal_.back(), offsets_stage_.back()));
  g_.setZero(rows);
  gx_.setZero(rows, p.nx());
  gu_.setZero(rows, p.nu());
  w_.setZero(rows);
}

void AugmentedLagrangian::Reset(double rho) {
  rho_ = rho;
  for (auto& l : lambda_) l.setZero();
}

double AugmentedLagrangian::Value(const Problem& p, int k, ConstVec x, ConstVec u) {
  double v = 0;
  const bool terminal = k == p.N;
  const Eigen::VectorXd& lam = terminal ? lambda_.back() : lambda_[k];
  for (size_t c = 0; c < p.constraints.size(); ++c) {
    const auto& con = *p.constraints[c];
    const int n = terminal ? con.n_terminal() : con.n_stage();
    if (n == 0) continue;
    auto g = g_.head(n);
    if (terminal) con.Terminal(p.View(k), x, g);
    else con.Stage(p.View(k), x, u, g);
    const int off = terminal ? offsets_terminal_[c] : offsets_stage_[c];
    for (int i = 0; i < n; ++i) {
      const double l = lam[off + i], s = std::max(0.0, l + rho_ * g[i]);
      v += (s * s - l * l) / (2 * rho_);
    }
  }
  return v;
}

void AugmentedLagrangian::AddDerivatives(const Problem& p, int k, ConstVec x, ConstVec u, Vec lx, Vec lu, Mat lxx,
                                         Mat lux, Mat luu) {
  const bool terminal = k == p.N;
  const Eigen::VectorXd& lam = terminal ? lambda_.back() : lambda_[k];
  for (size_t c = 0; c < p.constraints.size(); ++c) {
    const auto& con = *p.constraints[c];
    const int n = terminal ? con.n_terminal() : con.n_stage();
    if (n == 0) continue;
    auto g = g_.head(n);
    auto gx = gx_.topRows(n);
    auto gu = gu_.topRows(n);
    if (terminal) {
      con.TerminalDiff(p.View(k), x, g, gx);
    } else {
      con.StageDiff(p.View(k), x, u, g, gx, gu);
    }
    const int off = terminal ? offsets_terminal_[c] : offsets_stage_[c];
    // d phi / d g = max(0, lambda + rho g); d2 phi / d g2 = rho on active rows.
    for (int i = 0; i < n; ++i) {
      const double s = std::max(0.0, lam[off + i] + rho_ * g[i]);
      if (s <= 0) continue;
      lx.noalias() += s * gx.row(i).transpose();
      lxx.noalias() += rho_ * gx.row(i).transpose() * gx.row(i);
      if (!terminal) {
        lu.noalias() += s * gu.row(i).transpose();
        luu.noalias() += rho_ * gu.row(i).transpose() * gu.row(i);
        lux.noalias() += rho_ * gu.row(i).transpose() * gx.row(i);
      }
    }
  }
}

double AugmentedLagrangian::UpdateMultipliers(const Problem& p, const Trajectory& traj) {
  double worst = 0;
  for (int k = 0; k <= p.N; ++k) {
    const bool terminal = k == p.N;
    Eigen::VectorXd& lam = terminal ? lambda_.back() : lambda_[k];
    for (size_t c = 0; c < p.constraints.size(); ++c) {
      const auto& con = *p.constraints[c];
      const int n = terminal ? con.n_terminal() : con.n_stage();
      if (n == 0) continue;
      auto g = g_.head(n);
      if (terminal) con.Terminal(p.View(k), traj.xs[k], g);
      else con.Stage(p.View(k), traj.xs[k], traj.us[k], g);
      const int off = terminal ? offsets_terminal_[c] : offsets_stage_[c];
      for (int i = 0; i < n; ++i) {
        worst = std::max(worst, g[i]);
        lam[off + i] = std::max(0.0, lam[off + i] + rho_ * g[i]);
      }
    }
  }
  return worst;
}

double AugmentedLagrangian::NodeViolation(const Problem& p, int k, ConstVec x, ConstVec u) {
  double worst = 0;
  const bool terminal = k == p.N;
  for (const auto& c : p.constraints) {
    const int n = terminal ? c->n_terminal() : c->n_stage();
    if (n == 0) continue;
    auto g = g_.head(n);
    if (terminal) c->Terminal(p.View(k), x, g);
    else c->Stage(p.View(k), x, u, g);
    worst = std::max(worst, g.maxCoeff());
  }
  return worst;
}

double AugmentedLagrangian::MaxViolation(const Problem& p, const Trajectory& traj) {
  double worst = NodeViolation(p, p.N, traj.xs[p.N], traj.us[0]);
  for (int k = 0; k < p.N; ++k) worst = std::max(worst, NodeViolation(p, k, traj.xs[k], traj.us[k]));
  return worst;
}

}  // namespace pneuma
