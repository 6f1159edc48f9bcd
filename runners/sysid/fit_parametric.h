#pragma once
// Fit of the parametric pressure model (docs/physics.md: "Parametric pressure model") to logs.
//
// Stage 1, steady state: c2, c3, c4 of s(u) by least squares of s(u_k) - p_k
//   over every row of the sweep logs (no holdout: the up and down halves of
//   the sweep cancel most of the lag bias only together); c_b, c_s from the
//   logged p_c, p_r of each row.
// Stage 2, rate: c7, c8, cg, c9 (and c5 when the data have volume motion, c6
//   when the volume varies), s(u) held, on the multi-step prediction error of
//   the training part of the random logs: windows of horizon_s (200 ms) from
//   the measured pressure, every residual p_pred(k+j | k) - p(k+j), j = 1..H.
//   c9 is searched as c9 = d + c7 cg (1 - sqrt(1 - c8^2)) with d > 0 and
//   |c8| < 1, so r(u) > 0 for every u during the search (not only at the end).
// Stage 3, refinement (optional, default on): every free constant together
//   on the same multi-step error.
// Volume-locked data cannot determine c5 (v_dot = 0) or c6 (tau = 1 + c6 v
// with v fixed only rescales r): they stay at their starting values (0).
#include <array>
#include <string>
#include <vector>

#include "pneuma/models/parametric.h"
#include "pneuma/runners/sysid/fit_data.h"
#include "pneuma/runners/sysid/least_squares.h"
#include "pneuma/runners/sysid/validation.h"

namespace pneuma::sysid {

struct ParametricFitSettings {
  double horizon_s = 0.2;   ///< prediction horizon of the multi-step error [s]
  int stride = 0;           ///< window start spacing [rows]; 0: a quarter of the horizon
  bool refine = true;       ///< run stage 3
  ParametricParams initial; ///< start values (spec defaults); c5, c6 stay here when not identifiable
  LeastSquaresOptions ls;
};

struct ParametricFit {
  ParametricParams params;
  std::vector<FitStage> stages;
  FitStage final_uncertainty;  ///< every free constant at the optimum (c9 direct), std from J^T J
  std::vector<std::string> notes;
  int horizon_steps = 0;
  bool fitted_c5 = false, fitted_c6 = false;
};

/// Runs the stages above. Throws std::invalid_argument when there is no
/// sweep log or no random log, naming what each log was taken for.
ParametricFit FitParametric(const std::vector<FitLog>& logs, const ParametricFitSettings& settings = {});

/// Online refit (docs/adaptation.md, "The refit"): how far one refit may move
/// each constant from the current one. Constant i (order c2, c3, c4, c5, c6,
/// c7, c8, c9, cg) stays within max(relative[i] |c_i|, absolute[i]) of its
/// current value: a closed-loop window moves the model in steps, never in one
/// jump, whatever the data say.
struct ParametricTrustRegion {
  std::array<double, 9> relative = {0.0, 0.2, 0.3, 0.0, 0.0, 0.2, 0.0, 0.3, 0.3};
  std::array<double, 9> absolute = {0.03, 0.5, 50.0, 0.01, 0.01, 2.0, 0.1, 0.5, 0.01};
  double Radius(int i, double current) const;
};

struct ParametricRefitSettings {
  double horizon_s = 0.2;  ///< prediction horizon of the multi-step error [s]
  int stride = 0;          ///< window start spacing [rows]; 0: a quarter of the horizon
  /// rho [kPa]: moving a constant by its typical magnitude (fit_parametric.cc
  /// kScale) costs as much as rho kPa of RMS prediction error. Closed-loop
  /// data excite some directions poorly; the pull keeps those at the current values.
  double regularization_kpa = 0.3;
  /// Each prediction window holds v, v_dot, p_c and p_r at its first row, as
  /// the planner holds a sample's inputs over its horizon: the constants are
  /// fitted (and validated) for the use they are put to. With moving muscles
  /// a fit on the logged v_dot rewards a c5 that the held v_dot turns into a
  /// wrong forecast.
  bool hold_inputs = true;
  ParametricTrustRegion trust;
  LeastSquaresOptions ls{40, 1e-7, 5.0, 0};
};

struct ParametricRefit {
  ParametricParams params;  ///< inside the trust region of the current constants
  FitStage stage;           ///< the solve (rms_kpa includes the regularization)
  /// Condition numbers of the scaled Jacobian of the data residuals (how well
  /// the window determines the free constants: 1e6 and above is poor) and of
  /// the regularized problem actually solved.
  double condition = 0, condition_regularized = 0;
};

/// Refits c2, c3, c4, c7, c8, c9, cg (and c5 / c6 when the volume moves /
/// varies) of `current` on the multi-step prediction error of rows
/// [begin, end) of log, bounded by the trust region and pulled toward
/// current. Throws std::invalid_argument when the rows hold no prediction window.
ParametricRefit RefitParametric(const SysidLog& log, std::size_t begin, std::size_t end,
                                const ParametricParams& current, const ParametricRefitSettings& settings = {});

/// RMS [kPa] of the multi-step prediction error of c over the windows of
/// rows [begin, end) (horizon_s, start every stride rows; 0: a quarter of
/// the horizon); NaN when the rows hold no window. hold_inputs: as
/// ParametricRefitSettings::hold_inputs.
double MultiStepRmsKpa(const SysidLog& log, std::size_t begin, std::size_t end, const ParametricParams& c,
                       double horizon_s, int stride = 0, bool hold_inputs = false);

/// Each constant of candidate clamped into the trust region around current.
ParametricParams ClampToTrustRegion(const ParametricParams& candidate, const ParametricParams& current,
                                    const ParametricTrustRegion& trust);

/// One-step map of the parametric model (its exact ZOH step, Pa).
StepPredictor ParametricPredictor(const ParametricParams& params);

/// The constants in the fit's order {c2, c3, c4, c5, c6, c7, c8, c9, cg} as
/// the models' parameter struct, so the fit's residuals call the models' own
/// ParametricExactStep and SteadyPressure with the constants as T.
template <class T>
ParametricParamsT<T> ParametricParamsOf(const std::array<T, 9>& c) {
  return {c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8]};
}

/// Row k of L to row k + 1 [Pa]: the models' exact step, constants as T.
/// `inputs` (default k): the row whose v, v_dot, p_c, p_r the step uses.
template <class T>
T ParametricFitStep(const ParametricParamsT<T>& c, const T& p, const SysidLog& L, std::size_t k) {
  return ParametricFitStep(c, p, L, k, k);
}
template <class T>
T ParametricFitStep(const ParametricParamsT<T>& c, const T& p, const SysidLog& L, std::size_t k, std::size_t inputs) {
  const std::size_t i = inputs;
  const ActuatorInputs in{L.v[i], L.v_dot[i], L.p_c[i], L.p_r[i]};
  return ParametricExactStep(c, p, L.u[k], in, L.p_c[i], L.p_r[i], L.t[k + 1] - L.t[k]);
}

}  // namespace pneuma::sysid
