#pragma once
// Forward-mode automatic differentiation for the model kernels.
//
// Every model equation is written once as a template on its scalar type; the
// same code then gives values (double), exact first derivatives (Dual<N>) and
// exact second derivatives (Dual2<N>, nested). Eigen's AutoDiffScalar with a
// fixed-size derivative vector lives on the stack, so none of this allocates.
// Eigen's nested AutoDiff does not support pow(); kernels use PowPos instead.
#include <Eigen/Core>
#include <cmath>
#include <type_traits>
#include <unsupported/Eigen/AutoDiff>

namespace pneuma {

template <int N>
using Dual = Eigen::AutoDiffScalar<Eigen::Matrix<double, N, 1>>;
template <int N>
using Dual2 = Eigen::AutoDiffScalar<Eigen::Matrix<Dual<N>, N, 1>>;

inline double Value(double x) { return x; }

/// The scalar of an expression mixing a parameter scalar S and a variable
/// scalar U: the non-double one (both non-double must be the same type).
template <class S, class U>
using ScalarOf = std::conditional_t<std::is_same_v<S, double>, U, S>;
template <class D>
double Value(const Eigen::AutoDiffScalar<D>& x) {
  return Value(x.value());
}

/// x^a for x > 0, written with exp/log so that it nests under AutoDiff.
template <class T>
T PowPos(const T& x, double a) {
  using std::exp;
  using std::log;
  return exp(a * log(x));
}

/// Independent variable number `i` of `N` for first derivatives.
template <int N>
Dual<N> SeedDual(double value, int i) {
  return Dual<N>(value, N, i);
}

/// Independent variable number `i` of `N` for second derivatives.
template <int N>
Dual2<N> SeedDual2(double value, int i) {
  Dual2<N> x(Dual<N>(value, N, i), N, i);
  return x;
}

}  // namespace pneuma
