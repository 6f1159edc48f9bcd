#include "pneuma/solvers/policy.h"

#include <algorithm>
#include <cmath>

namespace pneuma {

void Policy::Resize(int max_n, int nx, int nu) {
  nx_ = nx;
  nu_ = nu;
  K_.ResizeDense(max_n, nu, nx);
  ResizeBuffers(max_n);
}

void Policy::Resize(int max_n, const Problem& p) {
  nx_ = p.nx();
  nu_ = p.nu();
  K_.Resize(max_n, p);
  ResizeBuffers(max_n);
}

void Policy::ResizeBuffers(int max_n) {
  u_.assign(max_n, Eigen::VectorXd::Zero(nu_));
  x_.assign(max_n + 1, Eigen::VectorXd::Zero(nx_));
  N_ = 0;
}

void Policy::Assign(const SolveResult& r, int N, double t0, double dt, uint64_t stamp_ns) {
  N_ = std::min<int>(N, static_cast<int>(u_.size()));
  t0_ = t0;
  dt_ = dt;
  stamp_ns_ = stamp_ns;
  for (int k = 0; k < N_; ++k) {
    u_[k] = r.traj.us[k];
    x_[k] = r.traj.xs[k];
  }
  x_[N_] = r.traj.xs[N_];
  if (!r.has_gains) {
    K_.SetZero(N_);
  } else if (K_.SamePattern(r.K)) {
    K_.CopyStages(r.K, N_);
  } else {  // e.g. dense gains of a stacked solve into a block policy: keep the pattern's entries
    for (int k = 0; k < N_; ++k)
      for (int i = 0; i < nu_; ++i)
        for (int j = 0; j < K_.cols(i); ++j) K_.Row(k, i)[j] = r.K.At(k, i, K_.col0(i) + j);
  }
}

bool Policy::Action(double t, const double* x, double feedback_scale, double* u) const {
  if (N_ == 0) return false;
  // Queries land on node times computed along different paths (t0 + k*dt vs
  // a clock in ns): snap within 1e-6 of a step so a node is never read as the
  // end of the previous step.
  const double s = (t - t0_) / dt_;
  const bool inside = s + 1e-6 < N_;
  const int k = std::clamp(static_cast<int>(std::floor(s + 1e-6)), 0, N_ - 1);
  const double frac = std::clamp(s - k, 0.0, 1.0);
  for (int i = 0; i < nu_; ++i) {
    double v = u_[k][i];
    if (x && feedback_scale != 0.0) {
      const auto K = K_.Row(k, i);
      for (int j = 0; j < K_.cols(i); ++j) {
        const int c = K_.col0(i) + j;
        const double nominal = (1.0 - frac) * x_[k][c] + frac * x_[k + 1][c];
        v += feedback_scale * K[j] * (x[c] - nominal);
      }
    }
    u[i] = v;
  }
  return inside;
}

}  // namespace pneuma
