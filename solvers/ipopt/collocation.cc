#include "pneuma/solvers/ipopt/collocation.h"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

namespace pneuma::ipopt {
namespace {

using ConstMap = Eigen::Map<const Eigen::VectorXd>;

Eigen::VectorXd ProbeCommand(const Problem& p, double fraction) {
  Eigen::VectorXd u(p.nu());
  for (int j = 0; j < p.nu(); ++j) {
    const bool finite = std::isfinite(p.u_min[j]) && std::isfinite(p.u_max[j]);
    u[j] = finite ? p.u_min[j] + fraction * (p.u_max[j] - p.u_min[j]) : std::clamp(fraction, p.u_min[j], p.u_max[j]);
  }
  return u;
}

}  // namespace

std::string ClassifyStates(const Problem& p, std::vector<int>* role_out) {
  const Dynamics& d = *p.dynamics;
  const int nx = d.nx(), nu = d.nu(), nxc = d.nxc();
  if (nxc < 0) return "the dynamics have no continuous form (nxc < 0)";
  if (nxc > nx) return fmt::format("nxc = {} exceeds nx = {}", nxc, nx);
  constexpr int kUnknown = -2;
  std::vector<int> role(nx, kUnknown);
  for (int i = 0; i < nxc; ++i) {
    const int ix = d.ContinuousIndex(i);
    if (ix < 0 || ix >= nx || role[ix] != kUnknown)
      return fmt::format("ContinuousIndex({}) = {} is not a distinct state index", i, ix);
    role[ix] = -1;
  }
  if (nxc == nx) {
    if (role_out) *role_out = std::move(role);
    return {};
  }
  // The other states must be valve memories, w_{k+1} = u_j: a row of F that
  // copies one command (fu row = e_j, fx row = 0). Two probes at x0, which
  // need the problem's sampled inputs.
  if (auto why = p.Explain(); !why.empty()) return why;
  auto data = d.CreateData();
  Eigen::VectorXd xn(nx);
  Eigen::MatrixXd fx(nx, nx), fu(nx, nu);
  for (double fraction : {0.31, 0.77}) {
    const Eigen::VectorXd u = ProbeCommand(p, fraction);
    d.StepDiff(p.View(0), p.x0, u, xn, fx, fu, *data);
    for (int ix = 0; ix < nx; ++ix) {
      if (role[ix] == -1) continue;
      int copy = -1;
      for (int j = 0; j < nu; ++j)
        if (fu(ix, j) == 1.0 && fu.row(ix).cwiseAbs().sum() == 1.0 && fx.row(ix).isZero(0.0) && xn[ix] == u[j])
          copy = j;
      if (copy < 0 || (role[ix] != kUnknown && role[ix] != copy))
        return fmt::format(
            "state {} is neither continuous (ContinuousIndex) nor a valve memory (F does not copy a command into it)",
            ix);
      role[ix] = copy;
    }
  }
  if (role_out) *role_out = std::move(role);
  return {};
}

CollocationTranscription::CollocationTranscription(CollocationScheme scheme, std::vector<int> role)
    : scheme_(scheme), role_(std::move(role)) {}

void CollocationTranscription::Layout() {
  const Dynamics& d = *p_->dynamics;
  nxc_ = d.nxc();
  nm_ = HermiteSimpson() ? nxc_ : 0;
  stride_ = nu_ + nm_ + nxc_;
  rows_ = nxc_ + nm_ + ng_;
  n_ = N_ * stride_;
  m_ = N_ * rows_ + nt_;
  cidx_.resize(nxc_);
  std::vector<int> cpos(nx_, -1);
  for (int i = 0; i < nxc_; ++i) {
    cidx_[i] = d.ContinuousIndex(i);
    cpos[cidx_[i]] = i;
  }
  for (int k = 0; k <= N_; ++k) {
    int* cols = node_cols_.data() + static_cast<size_t>(k) * (nx_ + nu_);
    for (int ix = 0; ix < nx_; ++ix) {
      if (k == 0) cols[ix] = -1;
      else if (role_[ix] < 0) cols[ix] = XcOffset(k) + cpos[ix];
      else cols[ix] = UOffset(k - 1) + role_[ix];
    }
    for (int j = 0; j < nu_; ++j) cols[nx_ + j] = k < N_ ? UOffset(k) + j : -1;
  }
  for (Eigen::VectorXd* v : {&xa_, &xb_, &xm_, &fa_, &fb_, &fm_, &wa_, &wb_, &wm_}) v->setZero(nxc_);
  xfull_.setZero(nx_);
  xnext_.setZero(nx_);
  u_.setZero(nu_);
  for (Eigen::MatrixXd* f : {&fxa_, &fxb_, &fxm_}) f->setZero(nxc_, nxc_);
  for (Eigen::MatrixXd* f : {&fua_, &fub_, &fum_}) f->setZero(nxc_, nu_);
  hr_.setZero(nxc_ + nu_, nxc_ + nu_);
}

void CollocationTranscription::NodeState(int k, const double* z, Eigen::VectorXd& x) const {
  if (k == 0) {
    x = p_->x0;
    return;
  }
  for (int ix = 0; ix < nx_; ++ix)
    if (role_[ix] >= 0) x[ix] = z[UOffset(k - 1) + role_[ix]];  // w_k = u_{k-1}
  for (int ci = 0; ci < nxc_; ++ci) x[cidx_[ci]] = z[XcOffset(k) + ci];
}

void CollocationTranscription::NodeXc(int k, const double* z, Eigen::VectorXd& xc) const {
  for (int ci = 0; ci < nxc_; ++ci) xc[ci] = k == 0 ? p_->x0[cidx_[ci]] : z[XcOffset(k) + ci];
}

void CollocationTranscription::Bounds(double* z_l, double* z_u, double* c_l, double* c_u) const {
  for (int v = 0; v < n_; ++v) {
    z_l[v] = -kNoBound;
    z_u[v] = kNoBound;
  }
  for (int k = 0; k < N_; ++k)
    for (int j = 0; j < nu_; ++j) {
      z_l[UOffset(k) + j] = p_->u_min[j];
      z_u[UOffset(k) + j] = p_->u_max[j];
    }
  for (int r = 0; r < m_; ++r) {
    c_l[r] = -kNoBound;
    c_u[r] = 0.0;
  }
  for (int k = 0; k < N_; ++k)
    for (int i = 0; i < nxc_ + nm_; ++i) c_l[DefectRow(k) + i] = 0.0;
}

void CollocationTranscription::InitialPoint(const Trajectory* warm, double* z) {
  const Problem& p = *p_;
  bool use_xs = warm && static_cast<int>(warm->xs.size()) >= N_ + 1;
  for (int k = 1; use_xs && k <= N_; ++k) use_xs = warm->xs[k].size() == nx_;
  xfull_ = p.x0;
  for (int k = 0; k < N_; ++k) {
    if (warm) u_ = warm->us[k];
    else u_.setZero();
    Project(u_);
    Eigen::Map<Eigen::VectorXd>(z + UOffset(k), nu_) = u_;
    if (use_xs) xnext_ = warm->xs[k + 1];
    else p.dynamics->Step(p.View(k), xfull_, u_, xnext_, *data_);
    for (int ci = 0; ci < nxc_; ++ci) z[XcOffset(k + 1) + ci] = xnext_[cidx_[ci]];
    xfull_ = xnext_;
  }
  if (!HermiteSimpson()) return;
  const double h = p.dt;
  for (int k = 0; k < N_; ++k) {  // midpoints of the cubic through the nodes
    NodeXc(k, z, xa_);
    NodeXc(k + 1, z, xb_);
    const ConstMap u(z + UOffset(k), nu_);
    p.dynamics->Rate(p.View(k), xa_, u, fa_);
    p.dynamics->Rate(p.View(k), xb_, u, fb_);
    Eigen::Map<Eigen::VectorXd>(z + MidOffset(k), nxc_) = 0.5 * (xa_ + xb_) + (h / 8.0) * (fa_ - fb_);
  }
}

void CollocationTranscription::Extract(const double* z, Trajectory& traj) {
  for (int k = 0; k < N_; ++k) {
    traj.us[k] = ConstMap(z + UOffset(k), nu_);
    Project(traj.us[k]);
  }
  for (int k = 0; k <= N_; ++k) NodeState(k, z, traj.xs[k]);
}

bool CollocationTranscription::Defects(const double* z, double* c) {
  const Problem& p = *p_;
  const double h = p.dt;
  for (int k = 0; k < N_; ++k) {
    const StageView s = p.View(k);
    NodeXc(k, z, xa_);
    NodeXc(k + 1, z, xb_);
    const ConstMap u(z + UOffset(k), nu_);
    p.dynamics->Rate(s, xa_, u, fa_);
    p.dynamics->Rate(s, xb_, u, fb_);
    double* defect = c + DefectRow(k);
    if (HermiteSimpson()) {
      const ConstMap xm(z + MidOffset(k), nxc_);
      p.dynamics->Rate(s, xm, u, fm_);
      for (int i = 0; i < nxc_; ++i) {
        defect[i] = xb_[i] - xa_[i] - (h / 6.0) * (fa_[i] + 4.0 * fm_[i] + fb_[i]);
        defect[nxc_ + i] = xm[i] - 0.5 * (xa_[i] + xb_[i]) - (h / 8.0) * (fa_[i] - fb_[i]);
      }
    } else {
      for (int i = 0; i < nxc_; ++i) defect[i] = xb_[i] - xa_[i] - 0.5 * h * (fa_[i] + fb_[i]);
    }
    for (int i = 0; i < nxc_ + nm_; ++i)
      if (!std::isfinite(defect[i])) return false;
  }
  return true;
}

bool CollocationTranscription::WalkDefectJacobian(const double* z, TripletSink& sink) {
  const Problem& p = *p_;
  const double h = p.dt;
  for (int k = 0; k < N_; ++k) {
    if (sink.numeric()) {
      const StageView s = p.View(k);
      NodeXc(k, z, xa_);
      NodeXc(k + 1, z, xb_);
      const ConstMap u(z + UOffset(k), nu_);
      p.dynamics->RateDiff(s, xa_, u, fa_, fxa_, fua_);
      p.dynamics->RateDiff(s, xb_, u, fb_, fxb_, fub_);
      if (HermiteSimpson()) p.dynamics->RateDiff(s, ConstMap(z + MidOffset(k), nxc_), u, fm_, fxm_, fum_);
      if (!fxa_.allFinite() || !fua_.allFinite() || !fxb_.allFinite() || !fub_.allFinite() || !fxm_.allFinite() ||
          !fum_.allFinite())
        return false;
    }
    const int ca = XcOffset(k), cb = XcOffset(k + 1), cm = MidOffset(k), cu = UOffset(k), row = DefectRow(k);
    auto col = [](int base, int j) { return base >= 0 ? base + j : -1; };
    for (int i = 0; i < nxc_; ++i) {
      if (HermiteSimpson()) {
        for (int j = 0; j < nxc_; ++j) {  // defect: b - a - h/6 (fa + 4 fm + fb)
          const double d = i == j ? 1.0 : 0.0;
          sink.Add(row + i, col(ca, j), -d - (h / 6.0) * fxa_(i, j));
          sink.Add(row + i, cm + j, -(4.0 * h / 6.0) * fxm_(i, j));
          sink.Add(row + i, cb + j, d - (h / 6.0) * fxb_(i, j));
        }
        for (int j = 0; j < nu_; ++j)
          sink.Add(row + i, cu + j, -(h / 6.0) * (fua_(i, j) + 4.0 * fum_(i, j) + fub_(i, j)));
        for (int j = 0; j < nxc_; ++j) {  // midpoint: xm - (a + b)/2 - h/8 (fa - fb)
          const double d = i == j ? 1.0 : 0.0;
          sink.Add(row + nxc_ + i, col(ca, j), -0.5 * d - (h / 8.0) * fxa_(i, j));
          sink.Add(row + nxc_ + i, cm + j, d);
          sink.Add(row + nxc_ + i, cb + j, -0.5 * d + (h / 8.0) * fxb_(i, j));
        }
        for (int j = 0; j < nu_; ++j) sink.Add(row + nxc_ + i, cu + j, -(h / 8.0) * (fua_(i, j) - fub_(i, j)));
      } else {
        for (int j = 0; j < nxc_; ++j) {  // defect: b - a - h/2 (fa + fb)
          const double d = i == j ? 1.0 : 0.0;
          sink.Add(row + i, col(ca, j), -d - 0.5 * h * fxa_(i, j));
          sink.Add(row + i, cb + j, d - 0.5 * h * fxb_(i, j));
        }
        for (int j = 0; j < nu_; ++j) sink.Add(row + i, cu + j, -0.5 * h * (fua_(i, j) + fub_(i, j)));
      }
    }
  }
  return true;
}

// The defects are linear in z except through f: Ipopt's Lagrangian term
// lambda^T c contributes sum over evaluation points of d2(w^T f)(xc, u_k),
// w the point's weight: HS a: -(h/6) ld - (h/8) lm, b: -(h/6) ld + (h/8) lm,
// m: -(2h/3) ld; trapezoidal a, b: -(h/2) ld.
bool CollocationTranscription::WalkDefectHessian(const double* z, const double* lambda, TripletSink& sink) {
  const Problem& p = *p_;
  const double h = p.dt;
  const bool numeric = sink.numeric();
  const int points = HermiteSimpson() ? 3 : 2;
  for (int k = 0; k < N_; ++k) {
    if (numeric) {
      const ConstMap ld(lambda + DefectRow(k), nxc_);
      if (HermiteSimpson()) {
        const ConstMap lm(lambda + DefectRow(k) + nxc_, nxc_);
        wa_ = -(h / 6.0) * ld - (h / 8.0) * lm;
        wb_ = -(h / 6.0) * ld + (h / 8.0) * lm;
        wm_ = -(2.0 * h / 3.0) * ld;
        xm_ = ConstMap(z + MidOffset(k), nxc_);
      } else {
        wa_ = -(0.5 * h) * ld;
        wb_ = wa_;
      }
      NodeXc(k, z, xa_);
      NodeXc(k + 1, z, xb_);
    }
    for (int pt = 0; pt < points; ++pt) {
      const Eigen::VectorXd& xc = pt == 0 ? xa_ : pt == 1 ? xb_ : xm_;
      const Eigen::VectorXd& w = pt == 0 ? wa_ : pt == 1 ? wb_ : wm_;
      const int xcol = pt == 0 ? XcOffset(k) : pt == 1 ? XcOffset(k + 1) : MidOffset(k);
      if (numeric) {
        hr_.setZero();
        p.dynamics->RateHessian(p.View(k), xc, ConstMap(z + UOffset(k), nu_), w, hr_);
        if (!hr_.allFinite()) return false;
      }
      AddRateBlock(xcol, UOffset(k), sink);
    }
  }
  return true;
}

// hr_ over [xc; u_k] into the columns [xcol..; ucol..] (xcol < 0: xc is data).
void CollocationTranscription::AddRateBlock(int xcol, int ucol, TripletSink& sink) const {
  const int nr = nxc_ + nu_;
  auto col = [&](int a) { return a < nxc_ ? (xcol >= 0 ? xcol + a : -1) : ucol + (a - nxc_); };
  for (int a = 0; a < nr; ++a)
    for (int b = 0; b < nr; ++b) sink.Add(col(a), col(b), hr_(a, b));
}

IpoptOptions CollocationDefaultOptions() {
  IpoptOptions o;
  o.mu_strategy = "monotone";
  return o;
}

std::string IpoptCollocation::DoExplainUnsupported(const Problem& p) const { return ClassifyStates(p, nullptr); }

std::unique_ptr<Solver> IpoptCollocation::Clone() const {
  return std::make_unique<IpoptCollocation>(settings_, ipopt_options(), scheme_);
}

std::unique_ptr<Transcription> IpoptCollocation::MakeTranscription(const Problem& p) const {
  std::vector<int> role;
  if (auto why = ClassifyStates(p, &role); !why.empty()) throw std::invalid_argument(why);
  return std::make_unique<CollocationTranscription>(scheme_, std::move(role));
}

std::string IpoptCollocation::WhyNoExactHessian(const Problem& p) const {
  for (const auto& c : p.constraints)
    if (!c->IsLinear()) return fmt::format("path constraint {} is nonlinear and has no Hessian", c->name());
  const int nxc = p.dynamics->nxc(), nu = p.nu();
  std::vector<int> role;
  if (!ClassifyStates(p, &role).empty()) return "no continuous form";
  Eigen::VectorXd xc(nxc), lambda = Eigen::VectorXd::Ones(nxc), xdot(nxc);
  for (int i = 0; i < nxc; ++i) xc[i] = p.x0[p.dynamics->ContinuousIndex(i)];
  Eigen::MatrixXd H(nxc + nu, nxc + nu);
  try {
    p.dynamics->RateHessian(p.View(0), xc, ProbeCommand(p, 0.5), lambda, H);
  } catch (const std::exception& e) {
    return fmt::format("dynamics have no RateHessian ({})", e.what());
  }
  return {};
}

bool IpoptCollocation::SetBackendOption(const std::string& key, const std::string& value) {
  if (key != "scheme") return IpoptBackend::SetBackendOption(key, value);
  if (value == "trapezoidal") scheme_ = CollocationScheme::kTrapezoidal;
  else if (value == "hermite-simpson") scheme_ = CollocationScheme::kHermiteSimpson;
  else throw std::invalid_argument(fmt::format("setting scheme: expected trapezoidal or hermite-simpson, got '{}'", value));
  return true;
}

void IpoptCollocation::DescribeBackendSettings(std::map<std::string, std::string>& out) const {
  IpoptBackend::DescribeBackendSettings(out);
  out["scheme"] = scheme_ == CollocationScheme::kHermiteSimpson ? "hermite-simpson" : "trapezoidal";
}

}  // namespace pneuma::ipopt
