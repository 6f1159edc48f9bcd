#include "pneuma/problems/chamber_dynamics.h"

#include <stdexcept>

#include "pneuma/models/autodiff.h"
#include "pneuma/models/cvodes_chamber.h"
#include "pneuma/models/rk4.h"
#include "pneuma/models/tangent.h"

namespace pneuma {
namespace {

constexpr double kPaPerMPa = 1e6;

// Shared shape of the single-chamber models: p_next = P(p, u) in MPa,
// w_next = u. Derived classes give P as a template on the scalar type.
template <class Derived>
class ChamberMap : public Dynamics {
 public:
  int nx() const override { return 2; }
  int nu() const override { return 1; }
  int n_exo() const override { return 1; }
  bool StepDiffRollsOutLikeStep() const override { return true; }  // AD values: the double arithmetic

  void Step(const StageView& s, ConstVec x, ConstVec u, Vec xn, DynamicsData&) const override {
    xn[0] = self().PressureAt(x[0], u[0], s);
    xn[1] = u[0];
  }
  void StepDiff(const StageView& s, ConstVec x, ConstVec u, Vec xn, Mat fx, Mat fu, DynamicsData&) const override {
    double dp = 0, du = 0;
    xn[0] = self().PressureDiff(x[0], u[0], s, dp, du);
    xn[1] = u[0];
    fx(0, 0) = dp;
    fx(0, 1) = 0;
    fx(1, 0) = fx(1, 1) = 0;
    fu(0, 0) = du;
    fu(1, 0) = 1;
  }
  /// P and its derivatives in p and u, by forward-mode AD in both. A model
  /// with more structure shadows it (ParametricChamber).
  double PressureDiff(double p, double u, const StageView& s, double& dp, double& du) const {
    const Dual<2> r = self().PressureAt(SeedDual<2>(p, 0), SeedDual<2>(u, 1), s);
    dp = r.derivatives()(0);
    du = r.derivatives()(1);
    return r.value();
  }
  bool HasStepHessian() const override { return true; }
  void StepHessian(const StageView& s, ConstVec x, ConstVec u, ConstVec lambda, Mat H, DynamicsData&) const override {
    // z = [p, w, u]; only the pressure row is nonlinear.
    const Dual2<2> p = self().PressureAt(SeedDual2<2>(x[0], 0), SeedDual2<2>(u[0], 1), s);
    H.setZero();
    const auto& g = p.derivatives();
    H(0, 0) = lambda[0] * g(0).derivatives()(0);
    H(0, 2) = H(2, 0) = lambda[0] * g(0).derivatives()(1);
    H(2, 2) = lambda[0] * g(1).derivatives()(1);
  }

  int nxc() const override { return 1; }
  int ContinuousIndex(int) const override { return 0; }
  void Rate(const StageView& s, ConstVec xc, ConstVec u, Vec xdot) const override {
    xdot[0] = self().RateAt(xc[0], u[0], s);
  }
  void RateDiff(const StageView& s, ConstVec xc, ConstVec u, Vec xdot, Mat fx, Mat fu) const override {
    const Dual<2> r = self().RateAt(SeedDual<2>(xc[0], 0), SeedDual<2>(u[0], 1), s);
    xdot[0] = r.value();
    fx(0, 0) = r.derivatives()(0);
    fu(0, 0) = r.derivatives()(1);
  }
  void RateHessian(const StageView& s, ConstVec xc, ConstVec u, ConstVec lambda, Mat H) const override {
    const Dual2<2> r = self().RateAt(SeedDual2<2>(xc[0], 0), SeedDual2<2>(u[0], 1), s);
    const auto& g = r.derivatives();
    H(0, 0) = lambda[0] * g(0).derivatives()(0);
    H(0, 1) = H(1, 0) = lambda[0] * g(0).derivatives()(1);
    H(1, 1) = lambda[0] * g(1).derivatives()(1);
  }

 private:
  const Derived& self() const { return static_cast<const Derived&>(*this); }
};

class ParametricChamber final : public ChamberMap<ParametricChamber> {
 public:
  explicit ParametricChamber(const ParametricParams& c) : c_(c) {}
  ParametricParams& swappable() const { return c_; }  // SwappableParametricParams
  template <class T>
  T PressureAt(const T& p, const T& u, const StageView& s) const {
    const ActuatorInputs& in = s.exo[0];
    return ParametricExactStep(c_, p, u, in, in.p_c / kPaPerMPa, in.p_r / kPaPerMPa, s.dt);
  }
  // The step is affine in p: AD in u alone (one derivative instead of two
  // through exp, sqrt and the divisions), d/dp = decay. The planner's
  // derivative pass is most of its model work.
  double PressureDiff(double p, double u, const StageView& s, double& dp, double& du) const {
    const ActuatorInputs& in = s.exo[0];
    const ParametricStepParts<Tangent> parts =
        ParametricExactStepParts(c_, SeedTangent(u), in, in.p_c / kPaPerMPa, in.p_r / kPaPerMPa, s.dt);
    dp = parts.decay.v;
    du = p * parts.decay.d + parts.forced.d;
    return p * parts.decay.v + parts.forced.v;
  }
  template <class T>
  T RateAt(const T& p, const T& u, const StageView& s) const {
    const ActuatorInputs& in = s.exo[0];
    return ParametricPressureRate(c_, p, u, in, in.p_c / kPaPerMPa, in.p_r / kPaPerMPa);
  }

 private:
  // mutable: the planner that owns the problem swaps the constants between
  // solves (SwappableParametricParams); solvers see them as const.
  mutable ParametricParams c_;
};

class ThinPlateRk4 final : public ChamberMap<ThinPlateRk4> {
 public:
  ThinPlateRk4(const ThinPlateParams& p, int substeps) : model_(p), n_(substeps) {}
  template <class T>
  T RateAt(const T& p, const T& u, const StageView& s) const {
    return RateThrough(p, model_.Areas(u), s);
  }
  // The command is held over the step: the port areas (four exponentials)
  // are evaluated once, not at each of the 4 n_ stages.
  template <class T>
  T PressureAt(const T& p0, const T& u, const StageView& s) const {
    const PortAreas<T> areas = model_.Areas(u);
    return Rk4Substeps([&](const T& p) { return RateThrough(p, areas, s); }, p0, s.dt / n_, n_);
  }

 private:
  // The rate in MPa/s at p [MPa] through the port areas. Returns T, not an
  // AutoDiff quotient expression, which would outlive its operand.
  template <class T>
  T RateThrough(const T& p, const PortAreas<T>& areas, const StageView& s) const {
    return model_.PressureRateAt(T(p * kPaPerMPa), areas, s.exo[0]) / kPaPerMPa;
  }

  ThinPlateChamber model_;
  int n_;
};

// CVODES: the step and its sensitivities come from the integrator, not from
// AutoDiff; second derivatives are not offered (Ipopt uses L-BFGS there).
struct CvodesData final : DynamicsData {
  explicit CvodesData(const ThinPlateChamber& m, const IntegratorSettings& s)
      : stepper(m, 1, s.rtol, s.atol) {}
  CvodesChamberStepper stepper;
};

class ThinPlateCvodes final : public Dynamics {
 public:
  ThinPlateCvodes(const ThinPlateParams& p, const IntegratorSettings& s) : model_(p), settings_(s), rk4_(p, 1) {}
  int nx() const override { return 2; }
  int nu() const override { return 1; }
  int n_exo() const override { return 1; }
  std::unique_ptr<DynamicsData> CreateData() const override {
    return std::make_unique<CvodesData>(model_, settings_);
  }
  void Step(const StageView& s, ConstVec x, ConstVec u, Vec xn, DynamicsData& d) const override {
    const double p = x[0] * kPaPerMPa, uu = u[0];
    double pn;
    if (!static_cast<CvodesData&>(d).stepper.Step(&p, &uu, s.exo, s.dt, &pn, nullptr, nullptr))
      pn = std::numeric_limits<double>::quiet_NaN();  // integrator failure is data: the solver sees NaN
    xn[0] = pn / kPaPerMPa;
    xn[1] = u[0];
  }
  void StepDiff(const StageView& s, ConstVec x, ConstVec u, Vec xn, Mat fx, Mat fu, DynamicsData& d) const override {
    const double p = x[0] * kPaPerMPa, uu = u[0];
    double pn, dpdp, dpdu;
    if (!static_cast<CvodesData&>(d).stepper.Step(&p, &uu, s.exo, s.dt, &pn, &dpdp, &dpdu))
      pn = dpdp = dpdu = std::numeric_limits<double>::quiet_NaN();
    xn[0] = pn / kPaPerMPa;
    xn[1] = u[0];
    fx.setZero();
    fu.setZero();
    fx(0, 0) = dpdp;
    fu(0, 0) = dpdu / kPaPerMPa;
    fu(1, 0) = 1;
  }
  int nxc() const override { return 1; }
  int ContinuousIndex(int) const override { return 0; }
  void Rate(const StageView& s, ConstVec xc, ConstVec u, Vec xdot) const override { rk4_.Rate(s, xc, u, xdot); }
  void RateDiff(const StageView& s, ConstVec xc, ConstVec u, Vec xdot, Mat fx, Mat fu) const override {
    rk4_.RateDiff(s, xc, u, xdot, fx, fu);
  }
  void RateHessian(const StageView& s, ConstVec xc, ConstVec u, ConstVec l, Mat H) const override {
    rk4_.RateHessian(s, xc, u, l, H);
  }

 private:
  ThinPlateChamber model_;
  IntegratorSettings settings_;
  ThinPlateRk4 rk4_;  // for the continuous form only
};

class JointMap final : public Dynamics {
 public:
  JointMap(const JointParams& j, const ParametricParams& c, int n) : j_(j), c_(c), n_(n) {}
  int nx() const override { return 6; }
  int nu() const override { return 2; }
  int n_exo() const override { return 2; }
  bool StepDiffRollsOutLikeStep() const override { return true; }  // one Advance template, AD values

  // z = [th, th_dot, p1, p2, u1, u2]: the variables the continuous step depends on.
  template <class T>
  void Advance(const T* z, const StageView& s, T* xn) const {
    const double pc = s.exo[0].p_c / kPaPerMPa, pr = s.exo[0].p_r / kPaPerMPa, h = s.dt / n_;
    T x[4] = {z[0], z[1], z[2], z[3]};
    const T* u = z + 4;
    for (int step = 0; step < n_; ++step)
      Rk4Step<4>([&](const T* a, T* d) { JointRate(j_, c_, a, u, pc, pr, d); }, x, h);
    for (int i = 0; i < 4; ++i) xn[i] = x[i];
  }

  void Step(const StageView& s, ConstVec x, ConstVec u, Vec xn, DynamicsData&) const override {
    const double z[6] = {x[0], x[1], x[2], x[3], u[0], u[1]};
    double out[4];
    Advance(z, s, out);
    for (int i = 0; i < 4; ++i) xn[i] = out[i];
    xn[4] = u[0];
    xn[5] = u[1];
  }
  void StepDiff(const StageView& s, ConstVec x, ConstVec u, Vec xn, Mat fx, Mat fu, DynamicsData&) const override {
    Dual<6> z[6], out[4];
    for (int i = 0; i < 4; ++i) z[i] = SeedDual<6>(x[i], i);
    for (int i = 0; i < 2; ++i) z[4 + i] = SeedDual<6>(u[i], 4 + i);
    Advance(z, s, out);
    fx.setZero();
    fu.setZero();
    for (int i = 0; i < 4; ++i) {
      xn[i] = out[i].value();
      for (int j = 0; j < 4; ++j) fx(i, j) = out[i].derivatives()(j);
      for (int j = 0; j < 2; ++j) fu(i, j) = out[i].derivatives()(4 + j);
    }
    xn[4] = u[0];
    xn[5] = u[1];
    fu(4, 0) = fu(5, 1) = 1;
  }
  bool HasStepHessian() const override { return true; }
  void StepHessian(const StageView& s, ConstVec x, ConstVec u, ConstVec lambda, Mat H, DynamicsData&) const override {
    Dual2<6> z[6], out[4];
    for (int i = 0; i < 4; ++i) z[i] = SeedDual2<6>(x[i], i);
    for (int i = 0; i < 2; ++i) z[4 + i] = SeedDual2<6>(u[i], 4 + i);
    Advance(z, s, out);
    // Map z index to the index in [x (6); u (2)].
    const int at[6] = {0, 1, 2, 3, 6, 7};
    H.setZero();
    for (int r = 0; r < 4; ++r)
      for (int a = 0; a < 6; ++a)
        for (int b = 0; b < 6; ++b) H(at[a], at[b]) += lambda[r] * out[r].derivatives()(a).derivatives()(b);
  }

  int nxc() const override { return 4; }
  int ContinuousIndex(int i) const override { return i; }
  template <class T>
  void ContinuousRate(const T* z, const StageView& s, T* xdot) const {
    JointRate(j_, c_, z, z + 4, s.exo[0].p_c / kPaPerMPa, s.exo[0].p_r / kPaPerMPa, xdot);
  }
  void Rate(const StageView& s, ConstVec xc, ConstVec u, Vec xdot) const override {
    const double z[6] = {xc[0], xc[1], xc[2], xc[3], u[0], u[1]};
    double out[4];
    ContinuousRate(z, s, out);
    for (int i = 0; i < 4; ++i) xdot[i] = out[i];
  }
  void RateDiff(const StageView& s, ConstVec xc, ConstVec u, Vec xdot, Mat fx, Mat fu) const override {
    Dual<6> z[6], out[4];
    for (int i = 0; i < 4; ++i) z[i] = SeedDual<6>(xc[i], i);
    for (int i = 0; i < 2; ++i) z[4 + i] = SeedDual<6>(u[i], 4 + i);
    ContinuousRate(z, s, out);
    for (int i = 0; i < 4; ++i) {
      xdot[i] = out[i].value();
      for (int j = 0; j < 4; ++j) fx(i, j) = out[i].derivatives()(j);
      for (int j = 0; j < 2; ++j) fu(i, j) = out[i].derivatives()(4 + j);
    }
  }
  void RateHessian(const StageView& s, ConstVec xc, ConstVec u, ConstVec lambda, Mat H) const override {
    Dual2<6> z[6], out[4];
    for (int i = 0; i < 4; ++i) z[i] = SeedDual2<6>(xc[i], i);
    for (int i = 0; i < 2; ++i) z[4 + i] = SeedDual2<6>(u[i], 4 + i);
    ContinuousRate(z, s, out);
    H.setZero();
    for (int r = 0; r < 4; ++r)
      for (int a = 0; a < 6; ++a)
        for (int b = 0; b < 6; ++b) H(a, b) += lambda[r] * out[r].derivatives()(a).derivatives()(b);
  }

 private:
  JointParams j_;
  ParametricParams c_;
  int n_;
};

class LinearDynamics final : public Dynamics {
 public:
  LinearDynamics(Eigen::MatrixXd A, Eigen::MatrixXd B) : A_(std::move(A)), B_(std::move(B)) {}
  int nx() const override { return static_cast<int>(A_.rows()); }
  int nu() const override { return static_cast<int>(B_.cols()); }
  void Step(const StageView&, ConstVec x, ConstVec u, Vec xn, DynamicsData&) const override {
    xn.noalias() = A_ * x;
    xn.noalias() += B_ * u;
  }
  bool StepDiffRollsOutLikeStep() const override { return true; }  // StepDiff calls Step
  void StepDiff(const StageView& s, ConstVec x, ConstVec u, Vec xn, Mat fx, Mat fu, DynamicsData& d) const override {
    Step(s, x, u, xn, d);
    fx = A_;
    fu = B_;
  }
  bool HasStepHessian() const override { return true; }
  void StepHessian(const StageView&, ConstVec, ConstVec, ConstVec, Mat H, DynamicsData&) const override { H.setZero(); }

 private:
  Eigen::MatrixXd A_, B_;
};

}  // namespace

std::shared_ptr<const Dynamics> MakeParametricChamberDynamics(const ParametricParams& params) {
  return std::make_shared<ParametricChamber>(params);
}

ParametricParams* SwappableParametricParams(const Dynamics& d) {
  const auto* chamber = dynamic_cast<const ParametricChamber*>(&d);
  return chamber ? &chamber->swappable() : nullptr;
}

std::shared_ptr<const Dynamics> MakeThinPlateChamberDynamics(const ThinPlateParams& params,
                                                             const IntegratorSettings& integrator) {
  if (integrator.kind == Integrator::kRk4 && integrator.substeps < 1)
    throw std::invalid_argument("thin-plate RK4: substeps must be resolved to >= 1 (ProblemConfig::ThinPlateSubsteps)");
  if (integrator.kind == Integrator::kCvodes) return std::make_shared<ThinPlateCvodes>(params, integrator);
  return std::make_shared<ThinPlateRk4>(params, integrator.substeps);
}

std::shared_ptr<const Dynamics> MakeJointDynamics(const JointParams& joint, const ParametricParams& params,
                                                  int substeps) {
  if (auto why = joint.Explain(); !why.empty()) throw std::invalid_argument(why);
  return std::make_shared<JointMap>(joint, params, substeps);
}

std::shared_ptr<const Dynamics> MakeLinearDynamics(Eigen::MatrixXd A, Eigen::MatrixXd B) {
  return std::make_shared<LinearDynamics>(std::move(A), std::move(B));
}

}  // namespace pneuma
