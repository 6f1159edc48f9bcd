#include "pneuma/runners/sysid/fit_thinplate.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <stdexcept>

#include "pneuma/models/autodiff.h"
#include "pneuma/models/rk4.h"
#include "pneuma/models/thin_plate.h"

namespace pneuma::sysid {
namespace {

constexpr double kMinArea = 1e-14, kMaxArea = 1e-4;  // bounds of the stage-A areas [m^2]
constexpr double kStiffArea = 1.5e-6;  // port area [m^2] the stage-A integrator must stay stable for

/// RK4 substeps per sample of L: none longer than max_substep_s, nor than
/// 2 / lambda_max, the stiffest local rate of the ODE (port area a_ref [m^2]
/// fully open into the smallest logged volume, slope alpha*a1 of the
/// regularized flow at equal pressures); RK4 is stable up to h*lambda = 2.78.
int Substeps(const SysidLog& L, double max_substep_s, const ThinPlateOde& ode, double a_ref, double v_dead) {
  double v_min = L.v[0];
  for (double v : L.v) v_min = std::min(v_min, v);
  v_min = std::max(v_min + v_dead, 1e-9);
  const double lambda_max = ChamberStiffestRate(ode.gas, a_ref, v_min);
  const double h = std::min(max_substep_s, 2.0 / std::max(lambda_max, 1e-9));
  return std::max(1, static_cast<int>(std::ceil(L.MedianInterval() / h - 1e-9)));
}

/// The valve with the fitted shape constants as T (b = 1, a_leak held).
template <class T>
ValveParamsT<T> FittedValve(const T& a_max, const T& k, const T& u0, double a_leak) {
  return {a_max, T(a_leak), T(1.0), k, u0};
}

// ---- stage A ------------------------------------------------------------------

struct Hold {
  const SysidLog* log;
  std::size_t start;
  std::size_t steps;
};

/// Equal commands up to float noise in a log written by another tool (1 nV).
bool SameCommand(double a, double b) { return std::abs(a - b) <= 1e-9 * (1.0 + std::abs(a)); }

/// Holds of a constant command in rows [0, end) of L: runs of equal u whose
/// steps are contiguous, of at least min_steps steps; keyed by u rounded to 1 uV.
void FindHolds(const SysidLog& L, std::size_t end, std::size_t min_steps, std::map<double, std::vector<Hold>>& out) {
  end = std::min(end, L.size());
  const double med = L.MedianInterval();
  std::size_t a = 0;
  while (a < end) {
    std::size_t b = a;  // rows a..b share u[a], their steps contiguous
    while (b + 1 < end && SameCommand(L.u[b + 1], L.u[a]) && L.Contiguous(b, med)) ++b;
    // Steps a..b-1 predict p[a+1..b]; step b predicts p[b+1] under u[b] when p[b+1] is in range.
    const std::size_t steps = (b - a) + ((b + 1 < end && L.Contiguous(b, med)) ? 1 : 0);
    if (steps >= min_steps) out[std::round(L.u[a] * 1e6) * 1e-6].push_back(Hold{&L, a, steps});
    a = b + 1;
  }
}

/// Output error over the holds, parameters (ln a_c, ln a_out) [kPa].
struct AreaResiduals {
  const ThinPlateOde* ode;
  const std::vector<Hold>* holds;
  double v_dead;
  std::vector<int> substeps;  // per hold
  std::size_t total = 0;

  template <class T>
  void Eval(const T& la_c, const T& la_out, T* out) const {
    using std::exp;
    const T a_c = exp(la_c), a_out = exp(la_out), vd(v_dead);
    std::size_t i = 0;
    for (std::size_t h = 0; h < holds->size(); ++h) {
      const Hold& H = (*holds)[h];
      T p(H.log->p[H.start]);
      for (std::size_t j = 0; j < H.steps; ++j) {
        p = ode->Step(*H.log, H.start + j, p, a_c, a_out, vd, substeps[h]);
        out[i++] = (p - H.log->p[H.start + j + 1]) * 1e-3;
      }
    }
  }
};

/// Equation-error start: p_dot v / gain + kappa v_dot p / gain = a_c phi_c - a_out phi_r, linear in the areas.
std::pair<double, double> EquationErrorStart(const ThinPlateOde& ode, const std::vector<Hold>& holds, double v_dead) {
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  for (const Hold& H : holds) {
    const SysidLog& L = *H.log;
    for (std::size_t j = 0; j < H.steps; ++j) {
      const std::size_t k = H.start + j;
      const double dt = L.t[k + 1] - L.t[k], pm = 0.5 * (L.p[k] + L.p[k + 1]), vol = L.v[k] + v_dead;
      const double y = ((L.p[k + 1] - L.p[k]) / dt + ode.gas.kappa * L.v_dot[k] * pm / vol) * vol / ode.gas.gain;
      // The rate is linear in the areas: m_dot = a_c x_0 + a_out x_1, with the same port flows as the ODE.
      const PortFlows<double> unit = ChamberPortFlows(ode.gas.flow, 1.0, 1.0, pm, L.p_c[k], L.p_r[k]);
      const Eigen::Vector2d x(unit.supply, -unit.exhaust);
      A += x * x.transpose();
      b += x * y;
    }
  }
  double ac = 1e-9, ao = 1e-9;
  if (std::abs(A.determinant()) > 1e-30 * A.norm() * A.norm()) {
    const Eigen::Vector2d s = A.ldlt().solve(b);
    ac = s[0];
    ao = s[1];
  }
  // A non-positive area: refit the other alone.
  if (!(ac > 0) && A(1, 1) > 0) {
    ac = 1e-12;
    ao = (b[1] - A(1, 0) * ac) / A(1, 1);
  } else if (!(ao > 0) && A(0, 0) > 0) {
    ao = 1e-12;
    ac = (b[0] - A(0, 1) * ao) / A(0, 0);
  }
  return {std::clamp(std::isfinite(ac) ? ac : 1e-9, 1e-12, 1e-5), std::clamp(std::isfinite(ao) ? ao : 1e-9, 1e-12, 1e-5)};
}

AreaEstimate FitLevel(const ThinPlateOde& ode, double u, const std::vector<Hold>& holds, const ThinPlateFitSettings& s) {
  AreaResiduals res{&ode, &holds, s.dead_volume, {}, 0};
  for (const Hold& H : holds) {
    res.substeps.push_back(Substeps(*H.log, s.max_substep_s, ode, kStiffArea, s.dead_volume));
    res.total += H.steps;
  }
  LeastSquaresProblem prob;
  prob.num_params = 2;
  prob.num_residuals = static_cast<int>(res.total);
  prob.lower = Eigen::Vector2d::Constant(std::log(kMinArea));
  prob.upper = Eigen::Vector2d::Constant(std::log(kMaxArea));
  prob.scale = Eigen::Vector2d::Ones();
  prob.names = {"ln a_c", "ln a_out"};
  prob.residuals = [&res](const Eigen::VectorXd& th, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
    r.resize(static_cast<Eigen::Index>(res.total));
    if (!J) {
      std::vector<double> out(res.total);
      res.Eval(th[0], th[1], out.data());
      for (std::size_t i = 0; i < res.total; ++i) r[static_cast<Eigen::Index>(i)] = out[i];
      return;
    }
    std::vector<Dual<2>> out(res.total);
    res.Eval(SeedDual<2>(th[0], 0), SeedDual<2>(th[1], 1), out.data());
    J->resize(static_cast<Eigen::Index>(res.total), 2);
    for (std::size_t i = 0; i < res.total; ++i) {
      const auto e = static_cast<Eigen::Index>(i);
      r[e] = out[i].value();
      (*J)(e, 0) = out[i].derivatives()[0];
      (*J)(e, 1) = out[i].derivatives()[1];
    }
  };
  const auto [ac0, ao0] = EquationErrorStart(ode, holds, s.dead_volume);
  const LeastSquaresResult out = SolveLeastSquares(prob, Eigen::Vector2d(std::log(ac0), std::log(ao0)), s.ls);
  const ParameterUncertainty unc = EstimateUncertainty(out.jacobian, out.residuals);
  AreaEstimate a;
  a.u = u;
  a.a_c = std::exp(out.theta[0]);
  a.a_out = std::exp(out.theta[1]);
  a.log_std_c = unc.std_error[0];
  a.log_std_out = unc.std_error[1];
  // An area pinned to its lower bound is undetermined (it does not matter to the data).
  if (out.at_bound[0]) a.log_std_c = std::max(a.log_std_c, 1e3);
  if (out.at_bound[1]) a.log_std_out = std::max(a.log_std_out, 1e3);
  a.holds = static_cast<int>(holds.size());
  a.residuals = res.total;
  a.rms_kpa = std::sqrt(out.residuals.squaredNorm() / std::max<double>(1.0, static_cast<double>(res.total)));
  a.initial_rms_kpa = std::sqrt(2.0 * out.initial_cost / std::max<double>(1.0, static_cast<double>(res.total)));
  a.status = out.status;
  a.converged = out.converged;
  return a;
}

// ---- stages B and C ----------------------------------------------------------------

// Shape vector: [ln a_max, k, u0, v_dead (cm^3), ln a_seal]; each stage frees a subset.
constexpr int kShape = 5;
enum : int { kLnAmax, kK, kU0, kVdead, kLnSeal };
constexpr const char* kShapeNames[kShape] = {"ln a_max", "k", "u0", "v_dead_cm3", "ln a_seal"};
constexpr double kShapeLower[kShape] = {-25.0, 0.05, -3.0, -1e3, -40.0};
constexpr double kShapeUpper[kShape] = {-8.0, 50.0, 3.0, 1e3, -9.0};
constexpr double kShapeScale[kShape] = {1.0, 1.0, 0.1, 0.5, 1.0};
using Shape = std::array<double, kShape>;

template <class T>
std::array<T, kShape> MapShape(const Shape& base, const std::vector<int>& free, const T* x) {
  std::array<T, kShape> c;
  for (int i = 0; i < kShape; ++i) c[i] = T(base[i]);
  for (std::size_t j = 0; j < free.size(); ++j) c[free[j]] = x[j];
  return c;
}

struct GompertzResiduals {
  struct Point {
    double u, log_a, weight;
    bool supply;
  };
  std::vector<Point> points;
  double a_leak = 0;
  bool seal = false;  // a_seal adds to the exhaust side
  std::size_t count() const { return points.size(); }
  template <class T>
  void Eval(const std::array<T, kShape>& c, T* out) const {
    using std::exp;
    using std::log;
    const T a_max = exp(c[kLnAmax]);
    const T a_seal = seal ? T(exp(c[kLnSeal])) : T(0.0);
    for (std::size_t i = 0; i < points.size(); ++i) {
      const Point& q = points[i];
      const ValveParamsT<T> valve = FittedValve(a_max, c[kK], c[kU0], a_leak);
      const T a = q.supply ? SupplyArea(valve, q.u) : T(ExhaustArea(valve, q.u) + a_seal);
      out[i] = (log(a) - q.log_a) * q.weight;
    }
  }
};

struct ShapeWindowResiduals {
  const ThinPlateOde* ode;
  std::vector<Window> windows;
  std::vector<int> substeps;  // per window
  double a_leak = 0;
  bool seal = false;
  double a_seal_fixed = 0;
  std::size_t total = 0;
  std::size_t count() const { return total; }
  template <class T>
  void Eval(const std::array<T, kShape>& c, T* out) const {
    using std::exp;
    const T a_max = exp(c[kLnAmax]);
    const T a_seal = seal ? T(exp(c[kLnSeal])) : T(a_seal_fixed);
    const T v_dead = c[kVdead] * 1e-6;
    const ValveParamsT<T> valve = FittedValve(a_max, c[kK], c[kU0], a_leak);
    std::size_t i = 0;
    for (std::size_t w = 0; w < windows.size(); ++w) {
      const Window& W = windows[w];
      const SysidLog& L = *W.log;
      T p(L.p[W.start]);
      for (int j = 0; j < W.steps; ++j) {
        const std::size_t k = W.start + static_cast<std::size_t>(j);
        const T a_c = SupplyArea(valve, L.u[k]);
        const T a_out = ExhaustArea(valve, L.u[k]) + a_seal;
        p = ode->Step(L, k, p, a_c, a_out, v_dead, substeps[w]);
        out[i++] = (p - L.p[k + 1]) * 1e-3;
      }
    }
  }
};

template <int N, class R>
void EvalShapeDual(const R& res, const Shape& base, const std::vector<int>& free, const Eigen::VectorXd& th,
                   Eigen::VectorXd& r, Eigen::MatrixXd& J) {
  using T = Dual<N>;
  const std::size_t m = res.count();
  const int n = static_cast<int>(free.size());
  std::vector<T> x(static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j) x[static_cast<std::size_t>(j)] = SeedDual<N>(th[j], j);
  const auto c = MapShape<T>(base, free, x.data());
  std::vector<T> out(m);
  res.Eval(c, out.data());
  J.resize(static_cast<Eigen::Index>(m), n);
  for (std::size_t i = 0; i < m; ++i) {
    r[static_cast<Eigen::Index>(i)] = out[i].value();
    for (int j = 0; j < n; ++j) J(static_cast<Eigen::Index>(i), j) = out[i].derivatives()[j];
  }
}

/// Residuals in the free shape constants; derivatives by AutoDiff sized to them.
template <class R>
ResidualFunction ShapeResidualFunction(const R& res, const Shape& base, const std::vector<int>& free) {
  return [&res, base, free](const Eigen::VectorXd& th, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
    r.resize(static_cast<Eigen::Index>(res.count()));
    if (!J) {
      const auto c = MapShape<double>(base, free, th.data());
      res.Eval(c, r.data());
      return;
    }
    switch (free.size()) {
      case 1: return EvalShapeDual<1>(res, base, free, th, r, *J);
      case 2: return EvalShapeDual<2>(res, base, free, th, r, *J);
      case 3: return EvalShapeDual<3>(res, base, free, th, r, *J);
      case 4: return EvalShapeDual<4>(res, base, free, th, r, *J);
      default: return EvalShapeDual<kShape>(res, base, free, th, r, *J);
    }
  };
}

template <class R>
FitStage RunShapeStage(const std::string& name, const R& res, const std::vector<int>& free, Shape& c,
                       const LeastSquaresOptions& ls, const char* unit) {
  const int n = static_cast<int>(free.size());
  LeastSquaresProblem prob;
  prob.num_params = n;
  prob.num_residuals = static_cast<int>(res.count());
  prob.residuals = ShapeResidualFunction(res, c, free);
  prob.lower.resize(n);
  prob.upper.resize(n);
  prob.scale.resize(n);
  Eigen::VectorXd x0(n);
  for (int j = 0; j < n; ++j) {
    const int i = free[static_cast<std::size_t>(j)];
    prob.lower[j] = kShapeLower[i];
    prob.upper[j] = kShapeUpper[i];
    prob.scale[j] = kShapeScale[i];
    prob.names.emplace_back(kShapeNames[i]);
    x0[j] = std::clamp(c[i], kShapeLower[i], kShapeUpper[i]);
  }
  const LeastSquaresResult out = SolveLeastSquares(prob, x0, ls);
  for (int j = 0; j < n; ++j) c[free[static_cast<std::size_t>(j)]] = out.theta[j];
  const ParameterUncertainty u = EstimateUncertainty(out.jacobian, out.residuals);
  FitStage st;
  st.name = name;
  st.names = prob.names;
  st.values = out.theta;
  st.std_error = u.std_error;
  st.at_bound = out.at_bound;
  st.residuals = res.count();
  st.residual_unit = unit;
  st.rms_kpa = std::sqrt(2.0 * out.cost / std::max<double>(1.0, static_cast<double>(res.count())));
  st.initial_rms = std::sqrt(2.0 * out.initial_cost / std::max<double>(1.0, static_cast<double>(res.count())));
  st.iterations = out.iterations;
  st.status = out.status;
  st.converged = out.converged;
  return st;
}

}  // namespace

StepPredictor ThinPlatePredictor(const ThinPlateParams& params, double dead_volume, double max_substep_s) {
  auto chamber = std::make_shared<const ThinPlateChamber>(params);
  // Stability bound of RK4 as in Substeps, for this valve fully open.
  const double a_open = params.valve.a_max + params.valve.a_leak + params.a_seal;
  return [chamber, dead_volume, max_substep_s, a_open](const SysidLog& L, std::size_t k, double p) {
    const double dt = L.t[k + 1] - L.t[k];
    ActuatorInputs in;
    in.v = L.v[k] + dead_volume;
    in.v_dot = L.v_dot[k];
    in.p_c = L.p_c[k];
    in.p_r = L.p_r[k];
    const double h_max = std::min(max_substep_s, 2.0 / ChamberStiffestRate(chamber->gas(), a_open, in.v));
    const int n = std::max(1, static_cast<int>(std::ceil(dt / h_max - 1e-9)));
    const double u = L.u[k];
    return Rk4Substeps([&](double q) { return chamber->PressureRate(q, u, in); }, p, dt / n, n);
  };
}

ThinPlateFit FitThinPlate(const std::vector<FitLog>& logs, const ThinPlateFitSettings& s) {
  ThinPlateFit fit;
  fit.params.gas = s.gas;
  fit.params.delta = s.delta;
  fit.params.a_seal = s.a_seal;
  fit.params.valve.a_leak = s.a_leak;
  fit.params.valve.b = 1.0;
  fit.dead_volume = s.dead_volume;
  const ThinPlateOde ode(s.gas, s.delta);

  // ---- stage A ----
  std::map<double, std::vector<Hold>> levels;
  std::vector<double> volumes;
  std::string roles;
  for (const FitLog& f : logs) {
    roles += fmt::format("{}{} ({})", roles.empty() ? "" : ", ", f.log.source, ExcitationKindName(f.kind));
    if (f.kind != ExcitationKind::kSteps) continue;
    const double med = f.log.MedianInterval();
    const auto min_steps = static_cast<std::size_t>(std::max(2.0, std::ceil(s.min_hold_s / med)));
    FindHolds(f.log, f.train_end, min_steps, levels);
    for (std::size_t k = 0; k < f.train_end; ++k) volumes.push_back(f.log.v[k]);
  }
  if (volumes.empty())
    throw std::invalid_argument(fmt::format(
        "thin-plate fit needs at least one steps log (holds of constant commands); got {}. Name a log's kind "
        "explicitly with a prefix, e.g. steps:run1.csv",
        roles.empty() ? "no logs" : roles));
  if (levels.empty())
    throw std::invalid_argument(fmt::format("thin-plate fit: the steps logs' training parts hold no constant command "
                                            "for at least {} s after a change",
                                            s.min_hold_s));
  std::nth_element(volumes.begin(), volumes.begin() + static_cast<std::ptrdiff_t>(volumes.size() / 2), volumes.end());
  fit.logged_volume = volumes[volumes.size() / 2];
  for (const auto& [u, holds] : levels) fit.areas.push_back(FitLevel(ode, u, holds, s));

  // ---- stage B ----
  GompertzResiduals gres;
  gres.a_leak = s.a_leak;
  gres.seal = s.fit_seal;
  double a_big = 0;
  constexpr double kMaxLogStd = 3.0, kMinLogStd = 0.02;
  for (AreaEstimate& a : fit.areas) {
    if (a.log_std_c <= kMaxLogStd) {
      gres.points.push_back({a.u, std::log(a.a_c), 1.0 / std::max(a.log_std_c, kMinLogStd), true});
      a.used_c = true;
      a_big = std::max(a_big, a.a_c);
    }
    if (a.log_std_out <= kMaxLogStd) {
      gres.points.push_back({a.u, std::log(a.a_out), 1.0 / std::max(a.log_std_out, kMinLogStd), false});
      a.used_out = true;
      a_big = std::max(a_big, a.a_out);
    }
  }
  std::vector<int> free_b = {kLnAmax, kK, kU0};
  if (s.fit_seal) free_b.push_back(kLnSeal);
  if (gres.points.size() < free_b.size() + 1)
    throw std::invalid_argument(fmt::format("thin-plate fit: only {} port areas are determined by the step responses; "
                                            "the Gompertz shapes need more levels that open the ports",
                                            gres.points.size()));
  Shape c = {std::log(a_big > 0 ? a_big : 8e-7), 2.5, 0.4, s.dead_volume * 1e6,
             std::log(std::max(s.a_seal, 1e-12))};
  {
    // Start: the best (a_max, k, u0) on a coarse grid.
    double best = HUGE_VAL;
    Shape pick = c, trial = c;
    std::vector<double> r(gres.count());
    for (double fa : {0.8, 1.0, 1.25})
      for (double k : {1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0})
        for (double u0 = -0.4; u0 <= 1.01; u0 += 0.1) {
          trial[kLnAmax] = std::log(a_big * fa);
          trial[kK] = k;
          trial[kU0] = u0;
          gres.Eval(trial, r.data());
          double sse = 0;
          for (double e : r) sse += e * e;
          if (sse < best) {
            best = sse;
            pick = trial;
          }
        }
    c = pick;
  }
  fit.stages.push_back(RunShapeStage("Gompertz shapes on the port areas", gres, free_b, c, s.ls, "weighted ln area"));

  // ---- stage C ----
  bool moving = false;
  ShapeWindowResiduals wres{&ode, {}, {}, s.a_leak, s.fit_seal, s.a_seal, 0};
  const double a_ref = std::max(kStiffArea, 2.0 * std::exp(c[kLnAmax]));
  int H = 0;
  std::size_t natural = 0;  // windows at the natural stride, for the budget
  for (const FitLog& f : logs) {
    const int h = HorizonSteps(f.log, s.horizon_s);
    std::vector<Window> w;
    AppendWindows(f.log, 0, f.train_end, h, s.stride > 0 ? s.stride : std::max(1, h / 4), w);
    natural += w.size();
  }
  const double spread = s.max_windows > 0 && natural > static_cast<std::size_t>(s.max_windows)
                            ? static_cast<double>(natural) / s.max_windows
                            : 1.0;
  for (const FitLog& f : logs) {
    const int h = HorizonSteps(f.log, s.horizon_s);
    H = std::max(H, h);
    const int base_stride = s.stride > 0 ? s.stride : std::max(1, h / 4);
    AppendWindows(f.log, 0, f.train_end, h, static_cast<int>(std::ceil(base_stride * spread)), wres.windows);
    wres.substeps.resize(wres.windows.size(), Substeps(f.log, s.max_substep_s, ode, a_ref, s.dead_volume));
    if (VolumeSpread(f.log, 0, f.train_end) > 0.01) moving = true;
  }
  for (const Window& w : wres.windows) wres.total += static_cast<std::size_t>(w.steps);
  fit.horizon_steps = H;
  fit.substeps = wres.substeps.empty() ? 0 : wres.substeps.front();
  std::vector<int> free_c = {kLnAmax, kK, kU0};
  if (moving) free_c.push_back(kVdead);
  if (s.fit_seal) free_c.push_back(kLnSeal);
  fit.dead_volume_fitted = moving && s.refine;
  if (!moving)
    fit.notes.push_back(fmt::format(
        "dead volume held at {:.4g} cm^3: the logs are volume-locked, so the ODE depends on the areas only through "
        "a / (v + v_dead) and v_dead is not identifiable; the areas are relative to the logged volume",
        s.dead_volume * 1e6));
  if (s.refine && wres.total > free_c.size())
    fit.stages.push_back(RunShapeStage("refinement: Gompertz shapes on the multi-step error of every training log", wres,
                                       free_c, c, s.ls, "kPa"));
  else if (moving && !s.refine)
    fit.notes.push_back("the logs move the piston, but the dead volume is only fitted by the refinement stage");

  fit.params.valve.a_max = std::exp(c[kLnAmax]);
  fit.params.valve.k = c[kK];
  fit.params.valve.u0 = c[kU0];
  if (s.fit_seal) fit.params.a_seal = std::exp(c[kLnSeal]);
  if (fit.dead_volume_fitted) fit.dead_volume = c[kVdead] * 1e-6;
  if (auto why = fit.params.Explain(); !why.empty()) throw std::runtime_error("thin-plate fit produced invalid parameters: " + why);
  return fit;
}

}  // namespace pneuma::sysid
