#pragma once
// Thin-plate orifice mass flow per unit area (docs/physics.md: "Thin-plate orifice flow"),
// with the regularized subsonic band that bounds the slope at equal pressure.
#include "pneuma/models/autodiff.h"
#include "pneuma/models/gas.h"

namespace pneuma {

/// Constants of the flow function, derived once from the gas constants.
struct FlowConstants {
  double kappa = 1.4;
  double theta = 0;   ///< critical pressure ratio p_u/p_d at choke [-]
  double alpha = 0;   ///< subsonic coefficient [s/m]
  double beta = 0;    ///< choked coefficient [s/m]
  double delta = 0;   ///< width of the regularized band in y = 1 - p_d/p_u [-]
  double band_a1 = 0; ///< band polynomial z = alpha*p_u*(a1*y + a3*y^3)
  double band_a3 = 0;

  /// delta in (0, 1 - 1/theta): the band must sit inside the subsonic branch.
  static FlowConstants FromGas(const GasConstants& gas, double delta = 0.005);
};

/// h(y) = sqrt(r^(2/k) - r^((k+1)/k)) with r = 1 - y: the subsonic shape.
template <class T>
T SubsonicShape(double kappa, const T& y) {
  using std::sqrt;
  const T r = 1.0 - y;
  return sqrt(PowPos(r, 2.0 / kappa) - PowPos(r, (kappa + 1.0) / kappa));
}

/// z(p_u, p_d) for p_u >= p_d > 0 [kg/(s m^2)], regularized near p_u = p_d.
template <class T>
T ForwardFlow(const FlowConstants& c, const T& pu, const T& pd) {
  if (Value(pu) > c.theta * Value(pd)) return c.beta * pu;  // choked
  const T y = 1.0 - pd / pu;
  if (Value(y) < c.delta) return c.alpha * pu * (c.band_a1 * y + c.band_a3 * y * y * y);
  return c.alpha * pu * SubsonicShape(c.kappa, y);
}

/// phi(p_u, p_d): signed mass flow per unit area from p_u to p_d [kg/(s m^2)].
template <class T>
T Flow(const FlowConstants& c, const T& pu, const T& pd) {
  if (Value(pu) >= Value(pd)) return ForwardFlow(c, pu, pd);
  return -ForwardFlow(c, pd, pu);
}

/// The unregularized flow function, for tests and plots only.
double ExactFlow(const FlowConstants& c, double pu, double pd);

}  // namespace pneuma
