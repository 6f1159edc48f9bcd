#pragma once
// Port areas of the proportional 5/3 spool valve (spec pneumatics.md section 3).
#include <string>

#include "pneuma/models/autodiff.h"

namespace pneuma {

/// Gompertz port-area shapes. u is the valve command [V], centred on the spool's zero.
struct ValveParams {
  double a_max = 8.0e-7;    ///< fully open port area [m^2]
  double a_leak = 1.0e-10;  ///< area of a closed port [m^2]
  double b = 1.0;           ///< Gompertz displacement [-]; keep 1 (only ln(b)+k*u0 is identifiable)
  double k = 2.5;           ///< Gompertz growth [1/V]
  double u0 = 0.4;          ///< port opening offset [V]
  std::string Explain() const;
};

/// a_c(u): chamber-to-compressor area [m^2].
template <class T>
T SupplyArea(const ValveParams& v, const T& u) {
  using std::exp;
  return v.a_leak + v.a_max * exp(-v.b * exp(-v.k * (u - v.u0)));
}

/// a_r(u): chamber-to-room area [m^2].
template <class T>
T ExhaustArea(const ValveParams& v, const T& u) {
  using std::exp;
  return v.a_leak + v.a_max * exp(-v.b * exp(v.k * (u + v.u0)));
}

}  // namespace pneuma
