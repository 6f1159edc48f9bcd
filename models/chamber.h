#pragma once
// Thin-plate chamber pressure dynamics (docs/physics.md: "Chamber pressure dynamics"): the
// one home of the chamber pressure rate. The planner's dynamics, the
// simulated rig and the identification all evaluate it through
// ChamberPortFlows and ChamberPressureRate.
#include <string>

#include "pneuma/models/actuator_inputs.h"
#include "pneuma/models/gas.h"
#include "pneuma/models/thin_plate.h"
#include "pneuma/models/valve.h"

namespace pneuma {

/// Parameters of one thin-plate chamber. SI units. S: the scalar.
template <class S>
struct ThinPlateParamsT {
  GasConstantsT<S> gas;
  ValveParamsT<S> valve;
  S delta = S(0.005);  ///< regularized band of the flow function [-]
  S a_seal = S(0.0);   ///< air-seal leak area to the room [m^2]; 0 for a sealed cylinder
  /// Empty when valid, else what is wrong. Defined for double only.
  std::string Explain() const;
  template <class U>
  ThinPlateParamsT<U> Cast() const {
    return {gas.template Cast<U>(), valve.template Cast<U>(), U(delta), U(a_seal)};
  }
};
using ThinPlateParams = ThinPlateParamsT<double>;
template <>
std::string ThinPlateParamsT<double>::Explain() const;

/// The gas terms of the chamber ODE, derived once from the gas constants.
struct ChamberGas {
  FlowConstants flow;
  double gain = 0;   ///< kappa * R_s * T [J/kg]
  double kappa = 0;  ///< [-]
  /// Throws std::invalid_argument on invalid constants or band.
  static ChamberGas FromGas(const GasConstants& gas, double delta);
};

/// Mass flows of one chamber [kg/s]: in through the supply port, out through the exhaust side.
template <class T>
struct PortFlows {
  T supply, exhaust;
};

/// Port areas of one chamber [m^2]: supply, and exhaust (with any seal leak).
template <class T>
struct PortAreas {
  T supply, exhaust;
};

/// Section 4's m_dot terms: a_c phi(p_c, p) and a_out phi(p, p_r), a_out = a_r + a_seal.
template <class T>
PortFlows<T> ChamberPortFlows(const FlowConstants& f, const T& a_c, const T& a_out, const T& p, const T& p_c,
                              const T& p_r) {
  return {a_c * Flow(f, p_c, p), a_out * Flow(f, p, p_r)};
}

/// p_dot = kappa R_s T / v * m_dot - kappa (v_dot / v) p [Pa/s]; v [m^3] may carry derivatives (a fitted dead volume).
template <class T, class V>
T ChamberPressureRate(const ChamberGas& g, const T& m_dot, const T& p, const V& v, double v_dot) {
  return (g.gain / v) * m_dot - (g.kappa * v_dot / v) * p;
}

/// The rate from the port areas: ChamberPortFlows then ChamberPressureRate.
template <class T, class V>
T ChamberPressureRateFromAreas(const ChamberGas& g, const T& a_c, const T& a_out, const T& p, const V& v,
                               double v_dot, const T& p_c, const T& p_r) {
  const PortFlows<T> q = ChamberPortFlows(g.flow, a_c, a_out, p, p_c, p_r);
  return ChamberPressureRate(g, T(q.supply - q.exhaust), p, v, v_dot);
}

/// The stiffest local rate of the chamber ODE [1/s]: a port of `area` [m^2]
/// open into volume v [m^3] at equal pressures, where the regularized flow is
/// steepest (slope alpha * a1). Its inverse is the chamber's shortest time constant.
double ChamberStiffestRate(const ChamberGas& g, double area, double v);

/// Largest RK4 substep [s] inside RK4's stability region for this chamber,
/// every port fully open (a_max + a_leak + a_seal) into the smallest volume v_min [m^3].
double ThinPlateRk4StableSubstep(const ThinPlateParams& params, double v_min);

/// The chamber ODE p_dot = f(p, u; v, v_dot, p_c, p_r). Const after construction.
class ThinPlateChamber {
 public:
  explicit ThinPlateChamber(const ThinPlateParams& params);  // throws on invalid params

  const ThinPlateParams& params() const { return params_; }
  const FlowConstants& flow() const { return gas_.flow; }
  const ChamberGas& gas() const { return gas_; }

  /// Net mass flow into the chamber [kg/s] at pressure p [Pa], command u [V].
  template <class T>
  T NetMassFlow(const T& p, const T& u, const ActuatorInputs& in) const {
    const PortFlows<T> q = ChamberPortFlows(gas_.flow, T(SupplyArea(params_.valve, u)),
                                            T(ExhaustArea(params_.valve, u) + params_.a_seal), p, T(in.p_c), T(in.p_r));
    return q.supply - q.exhaust;
  }

  /// Port areas [m^2] at command u [V]: the supply port, and the exhaust
  /// port with the seal leak. Constant over a step at a held command, so an
  /// integrator computes them once per step (PressureRateAt), not per stage.
  template <class T>
  PortAreas<T> Areas(const T& u) const {
    return {T(SupplyArea(params_.valve, u)), T(ExhaustArea(params_.valve, u) + params_.a_seal)};
  }

  /// Pressure rate [Pa/s] at pressure p [Pa] through the port areas `a`.
  template <class T>
  T PressureRateAt(const T& p, const PortAreas<T>& a, const ActuatorInputs& in) const {
    return ChamberPressureRateFromAreas(gas_, a.supply, a.exhaust, p, in.v, in.v_dot, T(in.p_c), T(in.p_r));
  }

  /// Pressure rate [Pa/s] at pressure p [Pa], command u [V].
  template <class T>
  T PressureRate(const T& p, const T& u, const ActuatorInputs& in) const {
    return PressureRateAt(p, Areas(u), in);
  }

 private:
  ThinPlateParams params_;
  ChamberGas gas_;
};

}  // namespace pneuma
