#pragma once
// The one classical Runge-Kutta (RK4) step of the project: every explicit
// integrator (planning dynamics, simulated rig cross-check, identification,
// plant simulation) advances through Rk4StepTimed.
#include <array>

namespace pneuma {

/// RK4 is stable on the negative real axis for h * lambda up to this value.
inline constexpr double kRk4RealStabilityLimit = 2.785;

/// Scratch vectors of an n-dimensional step, each of n entries, sized once by the caller.
template <class T>
struct Rk4Scratch {
  T* k1;
  T* k2;
  T* k3;
  T* k4;
  T* xt;
};

/// One RK4 step of x' = rate(t, x) over h, x (n entries) updated in place.
/// rate(t, x, xdot) writes xdot and returns false when it cannot (the step
/// stops there, x unchanged); t is the time since the step's start (0, h/2, h/2, h).
template <class T, class Rate>
bool Rk4StepTimed(const Rate& rate, int n, T* x, double h, const Rk4Scratch<T>& w) {
  if (!rate(0.0, x, w.k1)) return false;
  for (int i = 0; i < n; ++i) w.xt[i] = x[i] + 0.5 * h * w.k1[i];
  if (!rate(0.5 * h, w.xt, w.k2)) return false;
  for (int i = 0; i < n; ++i) w.xt[i] = x[i] + 0.5 * h * w.k2[i];
  if (!rate(0.5 * h, w.xt, w.k3)) return false;
  for (int i = 0; i < n; ++i) w.xt[i] = x[i] + h * w.k3[i];
  if (!rate(h, w.xt, w.k4)) return false;
  for (int i = 0; i < n; ++i) x[i] = x[i] + (h / 6.0) * (w.k1[i] + 2.0 * w.k2[i] + 2.0 * w.k3[i] + w.k4[i]);
  return true;
}

/// An autonomous N-state step: rate(x, xdot) (void), scratch on the stack.
template <int N, class T, class Rate>
void Rk4Step(const Rate& rate, T* x, double h) {
  std::array<T, N> k1, k2, k3, k4, xt;
  Rk4StepTimed(
      [&rate](double, const T* a, T* d) {
        rate(a, d);
        return true;
      },
      N, x, h, Rk4Scratch<T>{k1.data(), k2.data(), k3.data(), k4.data(), xt.data()});
}

/// A scalar autonomous ODE p' = rate(p): n substeps of h, from p0.
template <class T, class Rate>
T Rk4Substeps(const Rate& rate, const T& p0, double h, int n) {
  T p = p0;
  for (int i = 0; i < n; ++i) Rk4Step<1>([&rate](const T* a, T* d) { *d = rate(*a); }, &p, h);
  return p;
}

}  // namespace pneuma
