#pragma once
// Gas constants of the thin-plate orifice model (spec pneumatics.md section 1).
#include <string>

namespace pneuma {

/// Properties of air under the isothermal assumption. SI units.
struct GasConstants {
  double kappa = 1.4;     ///< specific heat ratio [-]
  double R = 8.314;       ///< universal gas constant [J/(mol K)]
  double M = 0.029;       ///< molar mass of air [kg/mol]
  double T = 293.15;      ///< gas temperature [K]
  double C = 0.72;        ///< discharge coefficient [-]
  double Z = 0.99;        ///< compressibility factor [-]

  /// Specific gas constant R/M [J/(kg K)].
  double SpecificGasConstant() const { return R / M; }
  /// Empty when valid, else what is wrong (names the field).
  std::string Explain() const;
};

}  // namespace pneuma
