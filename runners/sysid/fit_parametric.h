#pragma once
// Fit of the parametric pressure model (pneumatics.md section 5) to logs.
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

/// One-step map of the parametric model (its exact ZOH step, Pa).
StepPredictor ParametricPredictor(const ParametricParams& params);

/// The step with every constant as the scalar type (for derivatives in the
/// constants): the same equations as ParametricExactStep. c = {c2, c3, c4,
/// c5, c6, c7, c8, c9, cg}.
template <class T>
T ParametricStepInParams(const T* c, const T& p, double u, double v, double v_dot, double p_c, double p_r,
                         double dt) {
  using std::exp;
  using std::sqrt;
  const double v_cm3 = v * 1e6, vdot_cm3 = v_dot * 1e6;
  const T tau = 1.0 + c[4] * v_cm3;
  const T ut = u - c[0];
  const T z = c[1] * ut + c[2] * ut * ut * ut;
  const T s = 0.5 * (p_c + p_r) + 0.5 * (p_c - p_r) * (z / sqrt(1.0 + z * z));
  const T sabs = sqrt(ut * ut + c[8] * c[8]) - c[8];
  const T r = c[5] * (sabs + c[6] * ut) + c[7];
  const T lam = (r - c[3] * vdot_cm3) / tau;
  const T x = lam * dt;
  T gain;
  if (std::abs(Value(x)) > 1e-5) {
    gain = (1.0 - exp(-x)) / lam;
  } else {
    gain = dt * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x / 24.0)));
  }
  return p * exp(-x) + s * r / tau * gain;
}

}  // namespace pneuma::sysid
