#pragma once
// Antagonistic 1-DoF joint driven by two muscles (docs/physics.md: "Antagonistic joint"),
// pressures by the parametric model in continuous form.
#include <string>

#include "pneuma/models/parametric.h"

namespace pneuma {

/// Geometry and load of the joint. SI units. S: the scalar.
template <class S>
struct JointParamsT {
  S area = S(6.8e-5);      ///< piston area A [m^2]
  S r_p = S(0.01);         ///< pulley radius [m]
  S l_mid = S(18.75e-3);   ///< chamber length at th = 0 [m]
  S v_dead = S(2.0e-6);    ///< dead volume per chamber [m^3]
  S inertia = S(5e-4);     ///< I [kg m^2]
  S b_j = S(0.01);         ///< viscous damping [N m s/rad]
  S k_j = S(0.05);         ///< spring stiffness [N m/rad]
  S th_max = S(0.5);       ///< |th| limit [rad]
  /// Empty when valid, else what is wrong. Defined for double only.
  std::string Explain() const;
  template <class U>
  JointParamsT<U> Cast() const {
    return {U(area), U(r_p), U(l_mid), U(v_dead), U(inertia), U(b_j), U(k_j), U(th_max)};
  }
};
using JointParams = JointParamsT<double>;
template <>
std::string JointParamsT<double>::Explain() const;

/// Number of continuous states: th, th_dot, p1, p2 (pressures in MPa).
inline constexpr int kJointContinuousStates = 4;

/// Chamber volume and rate of muscle i (0 or 1) at angle th, rate th_dot.
template <class T>
void JointChamberVolume(const JointParams& j, int i, const T& th, const T& th_dot, T& v, T& v_dot) {
  const double sign = (i == 0) ? 1.0 : -1.0;
  v = j.v_dead + j.area * (j.l_mid + sign * j.r_p * th);
  v_dot = sign * j.area * j.r_p * th_dot;
}

/// xdot of [th, th_dot, p1, p2] (p in MPa); p_c, p_r in MPa.
template <class T>
void JointRate(const JointParams& j, const ParametricParams& c, const T* x, const T* u, double p_c, double p_r,
               T* xdot) {
  const T& th = x[0];
  const T& th_dot = x[1];
  xdot[0] = th_dot;
  // Torque uses pressures in Pa; p_r cancels between the two chambers.
  const T torque = j.r_p * j.area * 1e6 * (x[2] - x[3]) - j.b_j * th_dot - j.k_j * th;
  xdot[1] = torque / j.inertia;
  for (int i = 0; i < 2; ++i) {
    T v, v_dot;
    JointChamberVolume(j, i, th, th_dot, v, v_dot);
    // The parametric model in continuous form with the chamber's own volume terms.
    const T tau = 1.0 + c.c6 * (v * 1e6);
    const T s = SteadyPressure(c, u[i], p_c, p_r);
    xdot[2 + i] = (s - x[2 + i]) * RelaxationRate(c, u[i]) / tau + c.c5 * (v_dot * 1e6) * x[2 + i] / tau;
  }
}

}  // namespace pneuma
