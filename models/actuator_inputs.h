#pragma once
// Measured, exogenous inputs of one actuator, held constant over a step.

namespace pneuma {

/// What the sensors give a planner per actuator. SI units.
struct ActuatorInputs {
  double v = 5.0e-6;       ///< chamber volume [m^3]
  double v_dot = 0.0;      ///< volume rate [m^3/s]
  double p_c = 620.0e3;    ///< compressor (supply) pressure, absolute [Pa]
  double p_r = 101.325e3;  ///< room (exhaust) pressure, absolute [Pa]
};

}  // namespace pneuma
