#pragma once
// Thin-plate chamber pressure dynamics (spec pneumatics.md section 4).
#include <string>

#include "pneuma/models/actuator_inputs.h"
#include "pneuma/models/gas.h"
#include "pneuma/models/thin_plate.h"
#include "pneuma/models/valve.h"

namespace pneuma {

/// Parameters of one thin-plate chamber. SI units.
struct ThinPlateParams {
  GasConstants gas;
  ValveParams valve;
  double delta = 0.005;  ///< regularized band of the flow function [-]
  double a_seal = 0.0;   ///< air-seal leak area to the room [m^2]; 0 for a sealed cylinder
  std::string Explain() const;
};

/// The chamber ODE p_dot = f(p, u; v, v_dot, p_c, p_r). Const after construction.
class ThinPlateChamber {
 public:
  explicit ThinPlateChamber(const ThinPlateParams& params);  // throws on invalid params

  const ThinPlateParams& params() const { return params_; }
  const FlowConstants& flow() const { return flow_; }

  /// Net mass flow into the chamber [kg/s] at pressure p [Pa], command u [V].
  template <class T>
  T NetMassFlow(const T& p, const T& u, const ActuatorInputs& in) const {
    const T pc(in.p_c), pr(in.p_r);
    return SupplyArea(params_.valve, u) * Flow(flow_, pc, p) -
           (ExhaustArea(params_.valve, u) + params_.a_seal) * Flow(flow_, p, pr);
  }

  /// Pressure rate [Pa/s].
  template <class T>
  T PressureRate(const T& p, const T& u, const ActuatorInputs& in) const {
    return (gain_ / in.v) * NetMassFlow(p, u, in) - (params_.gas.kappa * in.v_dot / in.v) * p;
  }

 private:
  ThinPlateParams params_;
  FlowConstants flow_;
  double gain_;  // kappa * R_s * T
};

}  // namespace pneuma
