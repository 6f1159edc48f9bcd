#pragma once
// The fitted first-order ("parametric") pressure model (docs/physics.md: "Parametric pressure model").
//
// The model is linear in p, so it works in any pressure unit as long as p,
// p_c and p_r share it: the planning problems use MPa. Volumes enter in cm^3.
#include <string>

#include "pneuma/models/actuator_inputs.h"
#include "pneuma/models/autodiff.h"

namespace pneuma {

/// Fitted constants. Defaults: volume-locked 5 cm^3 chamber (spec table, section 5).
/// S: the scalar (an AD type when the constants are fitted).
template <class S>
struct ParametricParamsT {
  S c2 = S(-0.0330);   ///< command offset of the centred command [V]
  S c3 = S(15.210);    ///< steady-state shape, linear [1/V]
  S c4 = S(1715.8);    ///< steady-state shape, cubic [1/V^3]
  S c5 = S(0.0);       ///< volume-rate term [s/cm^3 per (1/s)], i.e. [1/cm^3]
  S c6 = S(0.0);       ///< volume lag term [1/cm^3]
  S c7 = S(55.233);    ///< rate magnitude [1/(s V)]
  S c8 = S(0.19238);   ///< rate asymmetry [-]
  S c9 = S(3.2193);    ///< rate at the centred zero [1/s]
  S cg = S(0.08124);   ///< smoothing of |ut| [V]
  /// Empty when valid over the command range [u_min, u_max], else why not. Defined for double only.
  std::string Explain(double u_min = -5.0, double u_max = 5.0) const;
  template <class U>
  ParametricParamsT<U> Cast() const {
    return {U(c2), U(c3), U(c4), U(c5), U(c6), U(c7), U(c8), U(c9), U(cg)};
  }
};
using ParametricParams = ParametricParamsT<double>;
template <>
std::string ParametricParamsT<double>::Explain(double u_min, double u_max) const;

namespace parametric_detail {
template <class T>
T SmoothSign(const T& z) {  // sig(z) = z / sqrt(1 + z^2)
  using std::sqrt;
  return z / sqrt(1.0 + z * z);
}
}  // namespace parametric_detail

/// s(u): steady-state pressure, in the unit of p_c and p_r.
template <class U, class S, class T = ScalarOf<S, U>>
T SteadyPressure(const ParametricParamsT<S>& c, const U& u, double p_c, double p_r) {
  const T ut = u - c.c2;
  const double c_b = 0.5 * (p_c + p_r), c_s = 0.5 * (p_c - p_r);
  return c_b + c_s * parametric_detail::SmoothSign<T>(T(c.c3 * ut + c.c4 * ut * ut * ut));
}

/// r(u): relaxation rate [1/s]; positive for valid parameters.
template <class U, class S, class T = ScalarOf<S, U>>
T RelaxationRate(const ParametricParamsT<S>& c, const U& u) {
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
/// S: the constants' scalar, U: the command's; with both double-free they must agree.
template <class U, class S, class T = ScalarOf<S, U>>
ParametricStepParts<T> ParametricExactStepParts(const ParametricParamsT<S>& c, const U& u, const ActuatorInputs& in,
                                                double p_c, double p_r, double dt) {
  using std::exp;
  const double v_cm3 = in.v * 1e6, vdot_cm3 = in.v_dot * 1e6;
  const S tau = 1.0 + c.c6 * v_cm3;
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
template <class P, class U, class S, class T = ScalarOf<S, ScalarOf<P, U>>>
T ParametricExactStep(const ParametricParamsT<S>& c, const P& p, const U& u, const ActuatorInputs& in,
                      double p_c, double p_r, double dt) {
  const ParametricStepParts<ScalarOf<S, U>> s = ParametricExactStepParts(c, u, in, p_c, p_r, dt);
  return p * s.decay + s.forced;
}

}  // namespace pneuma
