#include "pneuma/problems/tracking_cost.h"

#include <cmath>

namespace pneuma {

double Rho::operator()(double e) const {
  if (kind == Penalty::kQuadratic) return e * e;
  return std::sqrt(e * e + eps * eps) - eps;
}
double Rho::D1(double e) const {
  if (kind == Penalty::kQuadratic) return 2 * e;
  return e / std::sqrt(e * e + eps * eps);
}
double Rho::D2(double e) const {
  if (kind == Penalty::kQuadratic) return 2;
  const double s = std::sqrt(e * e + eps * eps);
  return eps * eps / (s * s * s);
}

namespace {

class ChamberTrackingCost final : public Cost {
 public:
  explicit ChamberTrackingCost(const TrackingWeights& w)
      : w_(w), rp_{w.penalty, w.eps_p}, ru_{w.penalty, w.eps_u} {}
  int n_ref() const override { return 1; }

  double Stage(const StageView& s, ConstVec x, ConstVec u) const override {
    return w_.alpha_p * rp_(s.ref[0] - x[0]) + w_.alpha_u * ru_(w_.udes - u[0]) + w_.alpha_w * ru_(u[0] - x[1]);
  }
  using Cost::StageDiff;
  double StageDiff(const StageView& s, ConstVec x, ConstVec u, Vec lx, Vec lu, Mat lxx, Mat lux,
                   Mat luu) const override {
    const double ep = s.ref[0] - x[0], eu = w_.udes - u[0], du = u[0] - x[1];
    lx[0] = -w_.alpha_p * rp_.D1(ep);
    lx[1] = -w_.alpha_w * ru_.D1(du);
    lu[0] = -w_.alpha_u * ru_.D1(eu) + w_.alpha_w * ru_.D1(du);
    const double hw = w_.alpha_w * ru_.D2(du);
    lxx(0, 0) = w_.alpha_p * rp_.D2(ep);
    lxx(0, 1) = lxx(1, 0) = 0;
    lxx(1, 1) = hw;
    lux(0, 0) = 0;
    lux(0, 1) = -hw;
    luu(0, 0) = w_.alpha_u * ru_.D2(eu) + hw;
    return w_.alpha_p * rp_(ep) + w_.alpha_u * ru_(eu) + w_.alpha_w * ru_(du);
  }
  double Terminal(const StageView& s, ConstVec x) const override { return w_.alpha_p * rp_(s.ref[0] - x[0]); }
  double TerminalDiff(const StageView& s, ConstVec x, Vec lx, Mat lxx) const override {
    const double ep = s.ref[0] - x[0];
    lx[0] = -w_.alpha_p * rp_.D1(ep);
    lx[1] = 0;
    lxx.setZero();
    lxx(0, 0) = w_.alpha_p * rp_.D2(ep);
    return w_.alpha_p * rp_(ep);
  }

 private:
  TrackingWeights w_;
  Rho rp_, ru_;
};

// x = [th, th_dot, p1, p2, w1, w2]; the angle uses the pressure penalty's shape (eps_p in rad).
class JointTrackingCost final : public Cost {
 public:
  explicit JointTrackingCost(const TrackingWeights& w) : w_(w), rth_{w.penalty, w.eps_p}, ru_{w.penalty, w.eps_u} {}
  int n_ref() const override { return 1; }

  double Stage(const StageView& s, ConstVec x, ConstVec u) const override {
    double J = w_.alpha_th * rth_(s.ref[0] - x[0]) + CoContraction(s, x);
    for (int i = 0; i < 2; ++i) J += w_.alpha_u * ru_(w_.udes - u[i]) + w_.alpha_w * ru_(u[i] - x[4 + i]);
    return J;
  }
  using Cost::StageDiff;
  double StageDiff(const StageView& s, ConstVec x, ConstVec u, Vec lx, Vec lu, Mat lxx, Mat lux,
                   Mat luu) const override {
    lx.setZero();
    lxx.setZero();
    lux.setZero();
    luu.setZero();
    const double eth = s.ref[0] - x[0];
    double J = w_.alpha_th * rth_(eth) + CoContraction(s, x);
    lx[0] = -w_.alpha_th * rth_.D1(eth);
    lxx(0, 0) = w_.alpha_th * rth_.D2(eth);
    lx[2] = lx[3] = w_.alpha_cc;
    for (int i = 0; i < 2; ++i) {
      const double eu = w_.udes - u[i], du = u[i] - x[4 + i];
      J += w_.alpha_u * ru_(eu) + w_.alpha_w * ru_(du);
      const double hw = w_.alpha_w * ru_.D2(du);
      lx[4 + i] = -w_.alpha_w * ru_.D1(du);
      lu[i] = -w_.alpha_u * ru_.D1(eu) + w_.alpha_w * ru_.D1(du);
      lxx(4 + i, 4 + i) = hw;
      lux(i, 4 + i) = -hw;
      luu(i, i) = w_.alpha_u * ru_.D2(eu) + hw;
    }
    return J;
  }
  double Terminal(const StageView& s, ConstVec x) const override { return w_.alpha_th * rth_(s.ref[0] - x[0]); }
  double TerminalDiff(const StageView& s, ConstVec x, Vec lx, Mat lxx) const override {
    const double eth = s.ref[0] - x[0];
    lx.setZero();
    lxx.setZero();
    lx[0] = -w_.alpha_th * rth_.D1(eth);
    lxx(0, 0) = w_.alpha_th * rth_.D2(eth);
    return w_.alpha_th * rth_(eth);
  }

 private:
  double CoContraction(const StageView& s, ConstVec x) const {
    const double pr = s.exo ? s.exo[0].p_r * 1e-6 : 0.0;
    return w_.alpha_cc * ((x[2] - pr) + (x[3] - pr));
  }
  TrackingWeights w_;
  Rho rth_, ru_;
};

class QuadraticCost final : public Cost {
 public:
  QuadraticCost(Eigen::MatrixXd Q, Eigen::MatrixXd R, Eigen::MatrixXd Qf, Eigen::VectorXd xr)
      : Q_(std::move(Q)), R_(std::move(R)), Qf_(std::move(Qf)), xr_(std::move(xr)) {}
  double Stage(const StageView&, ConstVec x, ConstVec u) const override {
    return 0.5 * (x - xr_).dot(Q_ * (x - xr_)) + 0.5 * u.dot(R_ * u);
  }
  using Cost::StageDiff;
  double StageDiff(const StageView& s, ConstVec x, ConstVec u, Vec lx, Vec lu, Mat lxx, Mat lux,
                   Mat luu) const override {
    lx.noalias() = Q_ * (x - xr_);
    lu.noalias() = R_ * u;
    lxx = Q_;
    lux.setZero();
    luu = R_;
    return Stage(s, x, u);
  }
  double Terminal(const StageView&, ConstVec x) const override { return 0.5 * (x - xr_).dot(Qf_ * (x - xr_)); }
  double TerminalDiff(const StageView& s, ConstVec x, Vec lx, Mat lxx) const override {
    lx.noalias() = Qf_ * (x - xr_);
    lxx = Qf_;
    return Terminal(s, x);
  }

 private:
  Eigen::MatrixXd Q_, R_, Qf_;
  Eigen::VectorXd xr_;
};

}  // namespace

std::shared_ptr<const Cost> MakeChamberTrackingCost(const TrackingWeights& w) {
  return std::make_shared<ChamberTrackingCost>(w);
}
std::shared_ptr<const Cost> MakeJointTrackingCost(const TrackingWeights& w) {
  return std::make_shared<JointTrackingCost>(w);
}
std::shared_ptr<const Cost> MakeQuadraticCost(Eigen::MatrixXd Q, Eigen::MatrixXd R, Eigen::MatrixXd Qf,
                                              Eigen::VectorXd x_ref) {
  return std::make_shared<QuadraticCost>(std::move(Q), std::move(R), std::move(Qf), std::move(x_ref));
}

}  // namespace pneuma
