#pragma once
// Port areas of the proportional 5/3 spool valve (docs/physics.md: "Valve port areas").
#include <string>

#include "pneuma/models/autodiff.h"

namespace pneuma {

/// Gompertz port-area shapes. u is the valve command [V], centred on the spool's zero.
/// S is the scalar of the constants: double, or an AD type when they are fitted.
template <class S>
struct ValveParamsT {
  S a_max = S(8.0e-7);    ///< fully open port area [m^2]
  S a_leak = S(1.0e-10);  ///< area of a closed port [m^2]
  S b = S(1.0);           ///< Gompertz displacement [-]; keep 1 (only ln(b)+k*u0 is identifiable)
  S k = S(2.5);           ///< Gompertz growth [1/V]
  S u0 = S(0.4);          ///< port opening offset [V]
  /// Empty when valid, else what is wrong (names the field). Defined for double only.
  std::string Explain() const;
  template <class U>
  ValveParamsT<U> Cast() const {
    return {U(a_max), U(a_leak), U(b), U(k), U(u0)};
  }
};
using ValveParams = ValveParamsT<double>;
template <>
std::string ValveParamsT<double>::Explain() const;

/// a_c(u): chamber-to-compressor area [m^2].
template <class U, class S>
ScalarOf<S, U> SupplyArea(const ValveParamsT<S>& v, const U& u) {
  using std::exp;
  return v.a_leak + v.a_max * exp(-v.b * exp(-v.k * (u - v.u0)));
}

/// a_r(u): chamber-to-room area [m^2].
template <class U, class S>
ScalarOf<S, U> ExhaustArea(const ValveParamsT<S>& v, const U& u) {
  using std::exp;
  return v.a_leak + v.a_max * exp(-v.b * exp(v.k * (u + v.u0)));
}

}  // namespace pneuma
