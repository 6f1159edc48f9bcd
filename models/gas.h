#pragma once
// Gas constants of the thin-plate orifice model (docs/physics.md: "Gas constants").
#include <string>

namespace pneuma {

/// Properties of air under the isothermal assumption. SI units. S: the scalar.
template <class S>
struct GasConstantsT {
  S kappa = S(1.4);     ///< specific heat ratio [-]
  S R = S(8.314);       ///< universal gas constant [J/(mol K)]
  S M = S(0.029);       ///< molar mass of air [kg/mol]
  S T = S(293.15);      ///< gas temperature [K]
  S C = S(0.72);        ///< discharge coefficient [-]
  S Z = S(0.99);        ///< compressibility factor [-]

  /// Specific gas constant R/M [J/(kg K)].
  S SpecificGasConstant() const { return R / M; }
  /// Empty when valid, else what is wrong (names the field). Defined for double only.
  std::string Explain() const;
  template <class U>
  GasConstantsT<U> Cast() const {
    return {U(kappa), U(R), U(M), U(T), U(C), U(Z)};
  }
};
using GasConstants = GasConstantsT<double>;
template <>
std::string GasConstantsT<double>::Explain() const;

}  // namespace pneuma
