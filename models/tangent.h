#pragma once
// A value with one directional derivative: the cheapest forward-mode AD,
// for kernels differentiated in a single input (the parametric step in u).
// Same model templates as Dual<N>; Eigen's AutoDiffScalar with a 1-vector
// carries expression-template overhead that this plain pair of doubles does
// not (the planner's derivative pass evaluates it 4000 times per update).
#include <cmath>

namespace pneuma {

struct Tangent {
  double v = 0;  ///< value
  double d = 0;  ///< derivative along the seeded direction
  constexpr Tangent() = default;
  constexpr Tangent(double value) : v(value) {}  // NOLINT: constants mix in as in double code
  constexpr Tangent(double value, double derivative) : v(value), d(derivative) {}
  Tangent& operator+=(const Tangent& b) { v += b.v; d += b.d; return *this; }
  Tangent& operator-=(const Tangent& b) { v -= b.v; d -= b.d; return *this; }
  Tangent& operator*=(const Tangent& b) { d = d * b.v + v * b.d; v *= b.v; return *this; }
  Tangent& operator/=(const Tangent& b) { const double q = v / b.v; d = (d - q * b.d) / b.v; v = q; return *this; }
};

/// The independent variable: value x, derivative 1.
inline Tangent SeedTangent(double x) { return {x, 1.0}; }
inline double Value(const Tangent& x) { return x.v; }

inline Tangent operator-(const Tangent& a) { return {-a.v, -a.d}; }
inline Tangent operator+(const Tangent& a, const Tangent& b) { return {a.v + b.v, a.d + b.d}; }
inline Tangent operator+(const Tangent& a, double b) { return {a.v + b, a.d}; }
inline Tangent operator+(double a, const Tangent& b) { return {a + b.v, b.d}; }
inline Tangent operator-(const Tangent& a, const Tangent& b) { return {a.v - b.v, a.d - b.d}; }
inline Tangent operator-(const Tangent& a, double b) { return {a.v - b, a.d}; }
inline Tangent operator-(double a, const Tangent& b) { return {a - b.v, -b.d}; }
inline Tangent operator*(const Tangent& a, const Tangent& b) { return {a.v * b.v, a.d * b.v + a.v * b.d}; }
inline Tangent operator*(const Tangent& a, double b) { return {a.v * b, a.d * b}; }
inline Tangent operator*(double a, const Tangent& b) { return {a * b.v, a * b.d}; }
inline Tangent operator/(const Tangent& a, const Tangent& b) {
  const double q = a.v / b.v;
  return {q, (a.d - q * b.d) / b.v};
}
inline Tangent operator/(const Tangent& a, double b) { return {a.v / b, a.d / b}; }
inline Tangent operator/(double a, const Tangent& b) {
  const double q = a / b.v;
  return {q, -q * b.d / b.v};
}
inline Tangent exp(const Tangent& a) {
  const double e = std::exp(a.v);
  return {e, e * a.d};
}
inline Tangent log(const Tangent& a) { return {std::log(a.v), a.d / a.v}; }
inline Tangent sqrt(const Tangent& a) {
  const double s = std::sqrt(a.v);
  return {s, 0.5 * a.d / s};
}

}  // namespace pneuma
