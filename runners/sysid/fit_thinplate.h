#pragma once
// Fit of the thin-plate valve model (docs/physics.md: "Thin-plate orifice flow", "Chamber pressure dynamics") to logs.
//
// Stage A, port areas per step: every hold of a constant command in the
//   training part of a steps log is a step response. For each command level
//   (all its holds together: from p_r after a full vent and from p_c after a
//   full fill) recover the supply area a_c and the total exhaust area
//   a_out = a_r + a_seal by least squares of the simulated pressure ODE
//   (RK4, output error over each whole hold) against the measurements, in
//   log-areas; started from an equation-error fit of the same ODE (linear in
//   the areas). The 1-sigma of each log-area comes from J^T J.
// Stage B, Gompertz shapes: a_max, k, u0 (b = 1 fixed: only ln b + k u0 is
//   identifiable; a_leak fixed, default 1e-10 m^2) by weighted least squares
//   of ln a_c(u), ln a_out(u) against the stage-A areas, each weighted by its
//   1/sigma (floored at 2 %; areas the data do not determine, sigma > 3, are
//   left out).
// Stage C, refinement (optional, default on): a_max, k, u0 directly on the
//   multi-step prediction error (200 ms windows) of every training log.
// The effective dead volume v_dead (v_eff = logged v + v_dead) is fitted in
//   stage C only when a training log moves the piston (relative volume
//   spread > 1 %): on a volume-locked chamber the ODE depends on the areas
//   only through a / v_eff, so v_dead is not identifiable there and stays at
//   its given value (default 0: the logged volume is the whole volume).
#include <string>
#include <vector>

#include "pneuma/models/chamber.h"
#include "pneuma/models/rk4.h"
#include "pneuma/runners/sysid/fit_data.h"
#include "pneuma/runners/sysid/least_squares.h"
#include "pneuma/runners/sysid/validation.h"

namespace pneuma::sysid {

struct ThinPlateFitSettings {
  double horizon_s = 0.2;       ///< window length of the stage-C error and the validation [s]
  int stride = 0;               ///< window start spacing [rows]; 0: a quarter of the horizon
  bool refine = true;           ///< run stage C
  GasConstants gas;             ///< taken as known
  double delta = 0.005;         ///< flow band (section 2)
  double a_leak = 1.0e-10;      ///< closed-port area, held [m^2]
  double a_seal = 0.0;          ///< seal leak [m^2]: held, or the start when fit_seal
  bool fit_seal = false;        ///< fit a_seal in stages B and C
  double dead_volume = 0.0;     ///< v_dead [m^3]: held, or the start when identifiable
  double max_substep_s = 1.0e-3;  ///< RK4 substep bound of the fit's integrator [s] (also capped for stability)
  int max_windows = 1500;       ///< stage-C budget: the stride grows until at most this many windows remain
  double min_hold_s = 0.1;      ///< shorter holds are not used as step responses [s]
  LeastSquaresOptions ls;
};

/// The ODE every stage's residuals integrate: the models' chamber pressure
/// rate (ChamberPressureRateFromAreas) with the areas and the dead volume as T,
/// advanced by the models' RK4 step.
struct ThinPlateOde {
  ChamberGas gas;
  ThinPlateOde(const GasConstants& g, double delta) : gas(ChamberGas::FromGas(g, delta)) {}

  template <class T>
  T Rate(const T& p, const T& a_c, const T& a_out, const T& vol, double v_dot, double p_c, double p_r) const {
    return ChamberPressureRateFromAreas(gas, a_c, a_out, p, vol, v_dot, T(p_c), T(p_r));
  }

  /// Row k of L to row k + 1, areas held, `n` RK4 substeps.
  template <class T>
  T Step(const SysidLog& L, std::size_t k, const T& p0, const T& a_c, const T& a_out, const T& v_dead, int n) const {
    const double dt = L.t[k + 1] - L.t[k];
    const T vol = L.v[k] + v_dead;
    const double vd = L.v_dot[k], pc = L.p_c[k], pr = L.p_r[k];
    return Rk4Substeps([&](const T& p) { return Rate(p, a_c, a_out, vol, vd, pc, pr); }, p0, dt / n, n);
  }
};

/// Stage-A result for one command level.
struct AreaEstimate {
  double u = 0;              ///< [V]
  double a_c = 0, a_out = 0; ///< supply and total exhaust area [m^2]
  double log_std_c = 0, log_std_out = 0;  ///< 1-sigma of ln a [-]
  int holds = 0;             ///< step responses used
  std::size_t residuals = 0;
  double rms_kpa = 0;
  double initial_rms_kpa = 0;  ///< at the equation-error start
  std::string status;          ///< Ipopt's
  bool converged = false;
  bool used_c = false, used_out = false;  ///< entered stage B
};

struct ThinPlateFit {
  ThinPlateParams params;        ///< gas, delta as given; fitted valve (+ a_seal)
  double dead_volume = 0;        ///< [m^3]
  bool dead_volume_fitted = false;
  double logged_volume = 0;      ///< median logged v of the steps logs [m^3]
  std::vector<AreaEstimate> areas;
  std::vector<FitStage> stages;  ///< B, then C when refined
  std::vector<std::string> notes;
  int horizon_steps = 0;
  int substeps = 0;              ///< RK4 substeps per sample used by the fit
};

/// Runs the stages above. Throws std::invalid_argument when no steps log is
/// given or no level has a usable hold.
ThinPlateFit FitThinPlate(const std::vector<FitLog>& logs, const ThinPlateFitSettings& settings = {});

/// One-step map of the thin-plate model: RK4 on ThinPlateChamber::PressureRate
/// with the volume v + dead_volume, substeps so that none exceeds max_substep_s
/// nor the RK4 stability bound for the fully open valve.
StepPredictor ThinPlatePredictor(const ThinPlateParams& params, double dead_volume, double max_substep_s = 1.0e-3);

}  // namespace pneuma::sysid
