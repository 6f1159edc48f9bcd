#pragma once
// The fitted first-order ("parametric") pressure model (spec pneumatics.md section 5).
//
// The model is linear in p, so it works in any pressure unit as long as p,
// p_c and p_r share it: the planning problems use MPa. Volumes enter in cm^3.
#include <string>

#include "pneuma/models/actuator_inputs.h"
#include "pneuma/models/autodiff.h"

namespace pneuma {

/// Fitted constants. Defaults: volume-locked 5 cm^3 chamber (spec table, section 5).
struct ParametricParams {
  double c2 = -0.0330;   ///< command offset of the centred command [V]
  double c3 = 15.210;    ///< steady-state shape, linear [1/V]
  double c4 = 1715.8;    ///< steady-state shape, cubic [1/V^3]
  double c5 = 0.0;       ///< volume-rate term [s/cm^3 per (1/s)], i.e. [1/cm^3]
  double c6 = 0.0;       ///< volume lag term [1/cm^3]
  double c7 = 55.233;    ///< rate magnitude [1/(s V)]
  double c8 = 0.19238;   ///< rate asymmetry [-]
  double c9 = 3.2193;    ///< rate at the centred zero [1/s]
  double cg = 0.08124;   ///< smoothing of |ut| [V]
  /// Empty when valid over the command range [u_min, u_max], else why not.
  std::string Explain(double u_min = -5.0, double u_max = 5.0) const;
};

namespace parametric_detail {
template <class T>
T SmoothSign(const T& z) {  // sig(z) = z / sqrt(1 + z^2)
  using std::sqrt;
  return z / sqrt(1.0 + z * z);
}
}  // namespace parametric_detail

/// s(u): steady-state pressure, in the unit of p_c and p_r.
template <class T>
T SteadyPressure(const ParametricParams& c, const T& u, double p_c, double p_r) {
  const T ut = u - c.c2;
  const double c_b = 0.5 * (p_c + p_r), c_s = 0.5 * (p_c - p_r);
  return c_b + c_s * parametric_detail::SmoothSign<T>(T(c.c3 * ut + c.c4 * ut * ut * ut));
}

/// r(u): relaxation rate [1/s]; positive for valid parameters.
template <class T>
T RelaxationRate(const ParametricParams& c, const T& u) {
  using std::sqrt;
  const T ut = u - c.c2;
  const T sabs = sqrt(ut * ut + c.cg * c.cg) - c.cg;
  return c.c7 * (sabs + c.c8 * ut) + c.c9;
}

/// Continuous form: p_dot in [p unit / s]. in.v, in.v_dot are SI; p_c, p_r in p's unit.
template <class T>
T ParametricPressureRate(const ParametricParams& c, const T& p, const T& u, const ActuatorInputs& in,
                         double p_c, double p_r) {
  const double v_cm3 = in.v * 1e6, vdot_cm3 = in.v_dot * 1e6;
  const double tau = 1.0 + c.c6 * v_cm3;
  return (SteadyPressure(c, u, p_c, p_r) - p) * RelaxationRate(c, u) / tau + c.c5 * vdot_cm3 * p / tau;
}

/// The exact step is affine in p: p_next = decay(u) p + forced(u).
template <class T>
struct ParametricStepParts {
  T decay, forced;
};

/// decay and forced of the exact zero-order-hold step over dt [s]. Apart,
/// derivatives need only seed u (d p_next / d p = decay).
template <class T>
ParametricStepParts<T> ParametricExactStepParts(const ParametricParams& c, const T& u, const ActuatorInputs& in,
                                                double p_c, double p_r, double dt) {
  using std::exp;
  const double v_cm3 = in.v * 1e6, vdot_cm3 = in.v_dot * 1e6;
  const double tau = 1.0 + c.c6 * v_cm3;
  const T r = RelaxationRate(c, u);
  const T lam = (r - c.c5 * vdot_cm3) / tau;
  const T x = lam * dt;
  const T decay = exp(-x);  // once: exp dominates the step's cost
  // (1 - e^-x)/lam, with its series where x is too small for the quotient.
  T gain;
  if (std::abs(Value(x)) > 1e-5) {
    gain = (1.0 - decay) / lam;
  } else {
    gain = dt * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x / 24.0)));
  }
  return {decay, T(SteadyPressure(c, u, p_c, p_r) * r / tau * gain)};
}

/// Exact zero-order-hold step over dt [s]: stable for any dt when the rate is positive.
template <class T>
T ParametricExactStep(const ParametricParams& c, const T& p, const T& u, const ActuatorInputs& in,
                      double p_c, double p_r, double dt) {
  const ParametricStepParts<T> s = ParametricExactStepParts(c, u, in, p_c, p_r, dt);
  return p * s.decay + s.forced;
}

}  // namespace pneuma
