#include "pneuma/runners/sysid/fit_parametric.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "pneuma/models/autodiff.h"
#include <Eigen/SVD>

namespace pneuma::sysid {
namespace {

constexpr int kN = 9;
using D = Dual<kN>;
using Consts = std::array<double, kN>;
enum : int { kC2, kC3, kC4, kC5, kC6, kC7, kC8, kC9, kCg };
constexpr const char* kNames[kN] = {"c2", "c3", "c4", "c5", "c6", "c7", "c8", "c9", "cg"};
// Bounds and typical magnitudes of each constant (the c9 entry bounds the
// margin d when the stage searches d instead of c9).
constexpr double kLower[kN] = {-1.0, 0.0, 0.0, -10.0, 0.0, 0.0, -0.99, 1e-3, 1e-3};
constexpr double kUpper[kN] = {1.0, 1e3, 1e6, 10.0, 10.0, 1e4, 0.99, 1e4, 2.0};
constexpr double kScale[kN] = {0.05, 10.0, 1000.0, 0.1, 0.1, 50.0, 0.2, 3.0, 0.08};

Consts ToArray(const ParametricParams& p) { return {p.c2, p.c3, p.c4, p.c5, p.c6, p.c7, p.c8, p.c9, p.cg}; }

/// Which constants a stage searches; with `margin`, the c9 slot holds d.
struct Parametrization {
  std::vector<int> free;
  bool margin = false;
  bool Has(int i) const { return std::find(free.begin(), free.end(), i) != free.end(); }
};

template <class T>
T RateMargin(const T& c7, const T& c8, const T& cg) {
  using std::sqrt;
  return c7 * cg * (1.0 - sqrt(1.0 - c8 * c8));
}

/// x (free values) -> every constant.
template <class T>
std::array<T, kN> Map(const Consts& base, const Parametrization& pz, const std::vector<T>& x) {
  std::array<T, kN> c;
  for (int i = 0; i < kN; ++i) c[i] = T(base[i]);
  for (std::size_t j = 0; j < pz.free.size(); ++j) c[pz.free[j]] = x[j];
  if (pz.margin && pz.Has(kC9)) c[kC9] = c[kC9] + RateMargin(c[kC7], c[kC8], c[kCg]);
  return c;
}

/// Every constant -> x.
Eigen::VectorXd ToX(const Consts& c, const Parametrization& pz) {
  Eigen::VectorXd x(static_cast<Eigen::Index>(pz.free.size()));
  for (std::size_t j = 0; j < pz.free.size(); ++j) {
    const int i = pz.free[j];
    x[static_cast<Eigen::Index>(j)] =
        (i == kC9 && pz.margin) ? c[kC9] - RateMargin(c[kC7], c[kC8], c[kCg]) : c[i];
  }
  return x;
}

/// s(u_k) - p_k over sweep rows [kPa].
struct StaticResiduals {
  struct Row {
    double u, p, p_c, p_r;
  };
  std::vector<Row> rows;
  std::size_t count() const { return rows.size(); }
  template <class T>
  void Eval(const std::array<T, kN>& c, T* out) const {
    const ParametricParamsT<T> params = ParametricParamsOf(c);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Row& r = rows[i];
      out[i] = (SteadyPressure(params, r.u, r.p_c, r.p_r) - r.p) * 1e-3;
    }
  }
};

/// Multi-step prediction errors over windows [kPa].
struct WindowResiduals {
  std::vector<Window> windows;
  std::size_t total = 0;
  bool hold_inputs = false;  // each window's inputs from its first row (ParametricRefitSettings)
  std::size_t count() const { return total; }
  template <class T>
  void Eval(const std::array<T, kN>& c, T* out) const {
    const ParametricParamsT<T> params = ParametricParamsOf(c);
    std::size_t i = 0;
    for (const Window& w : windows) {
      const SysidLog& L = *w.log;
      T p(L.p[w.start]);
      for (int j = 0; j < w.steps; ++j) {
        const std::size_t k = w.start + static_cast<std::size_t>(j);
        p = ParametricFitStep(params, p, L, k, hold_inputs ? w.start : k);
        out[i++] = (p - L.p[k + 1]) * 1e-3;
      }
    }
  }
};

template <class R>
ResidualFunction MakeResidualFunction(const R& res, const Consts& base, const Parametrization& pz) {
  return [&res, base, pz](const Eigen::VectorXd& theta, Eigen::VectorXd& r, Eigen::MatrixXd* jac) {
    const std::size_t m = res.count();
    const int n = static_cast<int>(pz.free.size());
    r.resize(static_cast<Eigen::Index>(m));
    if (jac == nullptr) {
      std::vector<double> x(theta.data(), theta.data() + n);
      const auto c = Map<double>(base, pz, x);
      res.Eval(c, r.data());
      return;
    }
    std::vector<D> x(static_cast<std::size_t>(n));
    for (int j = 0; j < n; ++j) x[static_cast<std::size_t>(j)] = SeedDual<kN>(theta[j], j);
    const auto c = Map<D>(base, pz, x);
    std::vector<D> out(m);
    res.Eval(c, out.data());
    jac->resize(static_cast<Eigen::Index>(m), n);
    for (std::size_t i = 0; i < m; ++i) {
      r[static_cast<Eigen::Index>(i)] = out[i].value();
      for (int j = 0; j < n; ++j) (*jac)(static_cast<Eigen::Index>(i), j) = out[i].derivatives()[j];
    }
  };
}

/// The window residuals, then the pull toward `center` of each free constant
/// (residual sqrt(m) rho (c_i - center_i) / scale_i: its cost per data
/// residual is rho^2 ((c_i - center_i) / scale_i)^2, beside the mean squared error).
struct RegularizedWindowResiduals {
  const WindowResiduals* win = nullptr;
  Consts center{};
  std::vector<int> free;
  double weight = 0;  // sqrt(m) rho
  std::size_t count() const { return win->count() + free.size(); }
  template <class T>
  void Eval(const std::array<T, kN>& c, T* out) const {
    win->Eval(c, out);
    const std::size_t m = win->count();
    for (std::size_t j = 0; j < free.size(); ++j) {
      const int i = free[j];
      out[m + j] = (c[i] - center[i]) * (weight / kScale[i]);
    }
  }
};

/// Bounds of a stage's constants (by constant index; the c9 entry bounds d
/// when the stage searches the margin).
struct Bounds {
  Consts lower, upper;
};
Bounds GlobalBounds() {
  Bounds b;
  for (int i = 0; i < kN; ++i) {
    b.lower[i] = kLower[i];
    b.upper[i] = kUpper[i];
  }
  return b;
}

/// Solves one stage from the constants c (updated in place) and reports it
/// in the direct constants (c9 itself), with the nominal uncertainty.
template <class R>
FitStage RunStage(const std::string& name, const R& res, const Parametrization& pz, Consts& c,
                  const LeastSquaresOptions& ls, const Bounds& bounds = GlobalBounds()) {
  const int n = static_cast<int>(pz.free.size());
  LeastSquaresProblem prob;
  prob.num_params = n;
  prob.num_residuals = static_cast<int>(res.count());
  prob.residuals = MakeResidualFunction(res, c, pz);
  prob.lower.resize(n);
  prob.upper.resize(n);
  prob.scale.resize(n);
  for (int j = 0; j < n; ++j) {
    const int i = pz.free[static_cast<std::size_t>(j)];
    prob.lower[j] = bounds.lower[i];
    prob.upper[j] = bounds.upper[i];
    prob.scale[j] = kScale[i];
    prob.names.push_back(i == kC9 && pz.margin ? "d (c9 margin)" : kNames[i]);
  }
  Eigen::VectorXd x0 = ToX(c, pz);
  for (int j = 0; j < n; ++j) x0[j] = std::clamp(x0[j], prob.lower[j], prob.upper[j]);
  const LeastSquaresResult out = SolveLeastSquares(prob, x0, ls);

  std::vector<double> xv(out.theta.data(), out.theta.data() + n);
  c = Map<double>(c, pz, xv);

  FitStage st;
  st.name = name;
  st.residuals = res.count();
  st.rms_kpa = std::sqrt(2.0 * out.cost / static_cast<double>(std::max<std::size_t>(1, res.count())));
  st.initial_rms = std::sqrt(2.0 * out.initial_cost / static_cast<double>(std::max<std::size_t>(1, res.count())));
  st.iterations = out.iterations;
  st.status = out.status;
  st.converged = out.converged;
  st.at_bound = out.at_bound;
  // Uncertainty in the direct constants at the optimum.
  Parametrization direct = pz;
  direct.margin = false;
  const ResidualFunction f = MakeResidualFunction(res, c, direct);
  Eigen::VectorXd r;
  Eigen::MatrixXd J;
  f(ToX(c, direct), r, &J);
  const ParameterUncertainty u = EstimateUncertainty(J, r);
  st.values = ToX(c, direct);
  st.std_error = u.std_error;
  for (int i : pz.free) st.names.emplace_back(kNames[i]);
  return st;
}

/// Windows of rows [begin, end) of log.
WindowResiduals WindowsOf(const SysidLog& log, std::size_t begin, std::size_t end, double horizon_s, int stride,
                          bool hold_inputs) {
  WindowResiduals win;
  win.hold_inputs = hold_inputs;
  const int h = HorizonSteps(log, horizon_s);
  AppendWindows(log, begin, end, h, stride > 0 ? stride : std::max(1, h / 4), win.windows);
  for (const Window& w : win.windows) win.total += static_cast<std::size_t>(w.steps);
  return win;
}

/// Condition number of J with its columns scaled by the constants' typical magnitudes.
double ScaledCondition(Eigen::MatrixXd J, const std::vector<int>& free) {
  for (std::size_t j = 0; j < free.size(); ++j) J.col(static_cast<Eigen::Index>(j)) *= kScale[free[j]];
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J);
  const Eigen::VectorXd& sv = svd.singularValues();
  if (sv.size() == 0 || !(sv[sv.size() - 1] > 0)) return HUGE_VAL;
  return sv[0] / sv[sv.size() - 1];
}

}  // namespace

double ParametricTrustRegion::Radius(int i, double current) const {
  return std::max(relative[static_cast<std::size_t>(i)] * std::abs(current), absolute[static_cast<std::size_t>(i)]);
}

ParametricParams ClampToTrustRegion(const ParametricParams& candidate, const ParametricParams& current,
                                    const ParametricTrustRegion& trust) {
  const Consts cand = ToArray(candidate), cur = ToArray(current);
  Consts out;
  for (int i = 0; i < kN; ++i) {
    const double r = trust.Radius(i, cur[i]);
    out[i] = std::clamp(cand[i], cur[i] - r, cur[i] + r);
  }
  return ParametricParamsOf(out);
}

double MultiStepRmsKpa(const SysidLog& log, std::size_t begin, std::size_t end, const ParametricParams& c,
                       double horizon_s, int stride, bool hold_inputs) {
  const WindowResiduals win = WindowsOf(log, begin, end, horizon_s, stride, hold_inputs);
  if (win.total == 0) return std::nan("");
  std::vector<double> r(win.total);
  win.Eval(ToArray(c), r.data());
  double sse = 0;
  for (double e : r) sse += e * e;
  return std::sqrt(sse / static_cast<double>(r.size()));
}

ParametricRefit RefitParametric(const SysidLog& log, std::size_t begin, std::size_t end,
                                const ParametricParams& current, const ParametricRefitSettings& s) {
  const WindowResiduals win = WindowsOf(log, begin, end, s.horizon_s, s.stride, s.hold_inputs);
  if (win.total < 20)
    throw std::invalid_argument(fmt::format("refit: rows [{}, {}) of {} hold no {} s prediction window", begin, end,
                                            log.source, s.horizon_s));
  Parametrization pz{{kC2, kC3, kC4, kC7, kC8, kC9, kCg}, false};
  if (MaxVolumeRate(log, begin, end) > 1e-8) pz.free.push_back(kC5);
  if (VolumeSpread(log, begin, end) > 0.01) pz.free.push_back(kC6);
  const Consts cur = ToArray(current);
  Bounds b = GlobalBounds();
  for (int i = 0; i < kN; ++i) {
    const double r = s.trust.Radius(i, cur[i]);
    b.lower[i] = std::max(kLower[i], cur[i] - r);
    b.upper[i] = std::min(kUpper[i], cur[i] + r);
  }
  RegularizedWindowResiduals reg;
  reg.win = &win;
  reg.center = cur;
  reg.free = pz.free;
  reg.weight = std::sqrt(static_cast<double>(win.total)) * s.regularization_kpa;
  ParametricRefit out;
  Consts c = cur;
  out.stage = RunStage("online refit: regularized multi-step error", reg, pz, c, s.ls, b);
  out.params = ClampToTrustRegion(ParametricParamsOf(c), current, s.trust);  // Ipopt's interior may sit a hair outside
  Eigen::VectorXd r;
  Eigen::MatrixXd J;
  MakeResidualFunction(win, ToArray(out.params), pz)(ToX(ToArray(out.params), pz), r, &J);
  out.condition = ScaledCondition(J, pz.free);
  Eigen::MatrixXd Jr(J.rows() + static_cast<Eigen::Index>(pz.free.size()), J.cols());
  Jr.topRows(J.rows()) = J;
  Jr.bottomRows(static_cast<Eigen::Index>(pz.free.size())).setZero();
  for (std::size_t j = 0; j < pz.free.size(); ++j)
    Jr(J.rows() + static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(j)) = reg.weight / kScale[pz.free[j]];
  out.condition_regularized = ScaledCondition(Jr, pz.free);
  return out;
}

StepPredictor ParametricPredictor(const ParametricParams& params) {
  return [params](const SysidLog& L, std::size_t k, double p) { return ParametricFitStep(params, p, L, k); };
}

ParametricFit FitParametric(const std::vector<FitLog>& logs, const ParametricFitSettings& s) {
  ParametricFit fit;
  std::vector<const FitLog*> sweeps, randoms;
  std::string roles;
  for (const FitLog& f : logs) {
    if (f.kind == ExcitationKind::kSweep) sweeps.push_back(&f);
    if (f.kind == ExcitationKind::kRandom) randoms.push_back(&f);
    roles += fmt::format("{}{} ({})", roles.empty() ? "" : ", ", f.log.source, ExcitationKindName(f.kind));
    if (f.kind == ExcitationKind::kSteps)
      fit.notes.push_back(fmt::format("{}: a steps log; the parametric fit does not use it (its full-open "
                                      "fill/vent transients are outside what the first-order model can follow)",
                                      f.log.source));
  }
  if (sweeps.empty() || randoms.empty())
    throw std::invalid_argument(fmt::format(
        "parametric fit needs a sweep log (slowly varying u) for s(u) and a random log for the rate; got {}. Name "
        "a log's kind explicitly with a prefix, e.g. sweep:run1.csv",
        roles.empty() ? "no logs" : roles));
  Consts c = ToArray(s.initial);

  // ---- stage 1: s(u) on the sweeps ----
  StaticResiduals stat;
  for (const FitLog* f : sweeps)
    for (std::size_t k = 0; k < f->size(); ++k)
      stat.rows.push_back({f->log.u[k], f->log.p[k], f->log.p_c[k], f->log.p_r[k]});
  {
    // Start: c2 where the sweep crosses the mid pressure, (c3, c4) by a coarse grid.
    std::vector<double> mid_u;
    for (const auto& r : stat.rows)
      if (std::abs(r.p - 0.5 * (r.p_c + r.p_r)) < 0.1 * 0.5 * (r.p_c - r.p_r)) mid_u.push_back(r.u);
    if (!mid_u.empty()) {
      std::nth_element(mid_u.begin(), mid_u.begin() + static_cast<std::ptrdiff_t>(mid_u.size() / 2), mid_u.end());
      c[kC2] = std::clamp(mid_u[mid_u.size() / 2], kLower[kC2], kUpper[kC2]);
    }
    double best = HUGE_VAL;
    Consts trial = c, pick = c;
    std::vector<double> r(stat.count());
    for (double c3 : {1.0, 3.0, 10.0, 30.0, 100.0})
      for (double c4 : {0.0, 10.0, 100.0, 1e3, 1e4, 1e5}) {
        trial[kC3] = c3;
        trial[kC4] = c4;
        stat.Eval(trial, r.data());
        double sse = 0;
        for (double e : r) sse += e * e;
        if (sse < best) {
          best = sse;
          pick = trial;
        }
      }
    c = pick;
    c[kC4] = std::max(c[kC4], 1e-3);  // start inside the bounds
  }
  fit.stages.push_back(RunStage("steady state s(u): c2, c3, c4 on the sweep", stat, {{kC2, kC3, kC4}, false}, c, s.ls));

  // ---- stage 2: the rate on the random logs ----
  WindowResiduals win;
  int H = 0;
  bool moving = false, varying = false;
  for (const FitLog* f : randoms) {
    const int h = HorizonSteps(f->log, s.horizon_s);
    H = std::max(H, h);
    AppendWindows(f->log, 0, f->train_end, h, s.stride > 0 ? s.stride : std::max(1, h / 4), win.windows);
    if (MaxVolumeRate(f->log, 0, f->train_end) > 1e-8) moving = true;  // 0.01 cm^3/s
    if (VolumeSpread(f->log, 0, f->train_end) > 0.01) varying = true;
  }
  for (const Window& w : win.windows) win.total += static_cast<std::size_t>(w.steps);
  fit.horizon_steps = H;
  if (win.total < 20)
    throw std::invalid_argument(fmt::format("parametric fit: the random logs' training parts hold no {} s prediction "
                                            "window (too short, or split by gaps)",
                                            s.horizon_s));
  Parametrization rate{{kC7, kC8, kC9, kCg}, true};
  if (moving) rate.free.push_back(kC5);
  if (varying) rate.free.push_back(kC6);
  fit.fitted_c5 = moving;
  fit.fitted_c6 = varying;
  if (!moving) fit.notes.push_back(fmt::format("c5 held at {}: no volume motion (v_dot) in the random logs", c[kC5]));
  if (!varying) fit.notes.push_back(fmt::format("c6 held at {}: the volume does not vary in the random logs", c[kC6]));
  // r(u) starts from the given constants; a few rescaled starts guard against a poor local minimum.
  {
    Consts best_c = c;
    FitStage best;
    bool have = false;
    for (double scale : {1.0, 0.3, 3.0}) {
      Consts trial = c;
      trial[kC7] *= scale;
      trial[kC9] = std::max(trial[kC9] * scale, RateMargin(trial[kC7], trial[kC8], trial[kCg]) + 0.1);
      FitStage st = RunStage("rate r(u): c7, c8, c9, cg (+ c5, c6 with volume motion) on the random logs", win, rate,
                             trial, s.ls);
      if (!have || st.rms_kpa < best.rms_kpa) {
        best = st;
        best_c = trial;
        have = true;
      }
    }
    c = best_c;
    fit.stages.push_back(best);
  }

  // ---- stage 3: everything together ----
  Parametrization all = rate;
  all.free.insert(all.free.begin(), {kC2, kC3, kC4});
  if (s.refine) fit.stages.push_back(RunStage("refinement: every free constant on the random logs", win, all, c, s.ls));

  // Uncertainty of the final constants on the multi-step error.
  {
    Parametrization direct = all;
    direct.margin = false;
    const ResidualFunction f = MakeResidualFunction(win, c, direct);
    Eigen::VectorXd r;
    Eigen::MatrixXd J;
    f(ToX(c, direct), r, &J);
    const ParameterUncertainty u = EstimateUncertainty(J, r);
    FitStage& fu = fit.final_uncertainty;
    fu.name = "final constants on the random logs' multi-step error";
    for (int i : direct.free) fu.names.emplace_back(kNames[i]);
    fu.values = ToX(c, direct);
    fu.std_error = u.std_error;
    fu.residuals = static_cast<std::size_t>(r.size());
    fu.rms_kpa = std::sqrt(r.squaredNorm() / std::max<double>(1.0, static_cast<double>(r.size())));
    fu.converged = fit.stages.back().converged;
    fu.status = fit.stages.back().status;
  }
  for (std::size_t j = 0; j < fit.stages.back().names.size(); ++j)
    if (j < fit.stages.back().at_bound.size() && fit.stages.back().at_bound[j]) {
      const std::string& name = fit.stages.back().names[j];
      std::string why = fmt::format("{} ended at a bound of its search range", name);
      if (name == "c6" || name == "c5")
        why += " (with a moving piston the data may prefer tau ~ v, i.e. a rate ~ 1/v; c5, c6, c7, c9 are then "
               "determined only up to a nearly free common scale, which the predictions hardly notice)";
      fit.notes.push_back(why);
    }
  fit.params = ParametricParamsOf(c);
  if (auto why = fit.params.Explain(); !why.empty()) fit.notes.push_back("warning: fitted constants: " + why);
  return fit;
}

}  // namespace pneuma::sysid
