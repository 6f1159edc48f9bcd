#include "pneuma/runners/sysid/excitation.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>

namespace pneuma::sysid {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool Finite(double x) { return std::isfinite(x); }

std::size_t Ticks(double seconds, double rate_hz) {
  return static_cast<std::size_t>(std::max(1.0, std::round(seconds * rate_hz)));
}

void Hold(std::vector<double>& u, double value, double seconds, double rate_hz) {
  u.insert(u.end(), Ticks(seconds, rate_hz), value);
}

std::vector<double> Steps(const ExcitationSettings& s, double rate_hz) {
  std::vector<double> levels = s.steps.levels;
  if (s.steps.shuffle) {
    std::mt19937_64 rng(s.seed);
    for (std::size_t i = levels.size(); i > 1; --i) {  // Fisher-Yates with our own index draw (portable)
      const std::size_t j = static_cast<std::size_t>(rng() % i);
      std::swap(levels[i - 1], levels[j]);
    }
  }
  std::vector<double> u;
  for (double level : levels) {
    const double l = std::clamp(level, s.u_min, s.u_max);
    Hold(u, s.u_min, s.steps.reset_s, rate_hz);
    Hold(u, l, s.steps.hold_s, rate_hz);
    Hold(u, s.u_max, s.steps.reset_s, rate_hz);
    Hold(u, l, s.steps.hold_s, rate_hz);
  }
  return u;
}

std::vector<double> Sweep(const ExcitationSettings& s, double rate_hz) {
  const SweepPlan& w = s.sweep;
  const double edge = std::max(std::abs(s.u_min), std::abs(s.u_max));
  const auto speed = [&](double u) {
    const double a = std::abs(u);
    if (a <= w.center_halfwidth || edge <= w.center_halfwidth) return w.rate_center;
    const double f = std::min(1.0, (a - w.center_halfwidth) / (edge - w.center_halfwidth));
    return w.rate_center + (w.rate_edge - w.rate_center) * f;
  };
  std::vector<double> u;
  Hold(u, s.u_min, w.settle_s, rate_hz);
  const double dt = 1.0 / rate_hz;
  double x = s.u_min;
  while (x < s.u_max) {  // up
    x = std::min(s.u_max, x + speed(x) * dt);
    u.push_back(x);
  }
  while (x > s.u_min) {  // and down
    x = std::max(s.u_min, x - speed(x) * dt);
    u.push_back(x);
  }
  return u;
}

std::vector<double> Random(const ExcitationSettings& s, double rate_hz) {
  const RandomPlan& r = s.random;
  std::mt19937_64 rng(s.seed);
  // Portable uniform draws in [0, 1) (the std distributions are implementation-defined).
  const auto uniform = [&rng] { return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0); };
  const std::size_t n = Ticks(r.duration_s, rate_hz);
  std::vector<double> raw(n);
  std::size_t k = 0;
  while (k < n) {
    const double amp = uniform() < r.wide_fraction ? r.wide_amplitude : r.amplitude;
    const double level = amp * (2.0 * uniform() - 1.0);
    const double hold = r.hold_min_s + (r.hold_max_s - r.hold_min_s) * uniform();
    for (std::size_t j = Ticks(hold, rate_hz); j > 0 && k < n; --j) raw[k++] = level;
  }
  // 2nd-order Butterworth low-pass, bilinear transform with prewarping.
  const double wc = std::tan(kPi * std::min(r.cutoff_hz, 0.45 * rate_hz) / rate_hz);
  const double q = std::sqrt(2.0);
  const double norm = 1.0 / (1.0 + q * wc + wc * wc);
  const double b0 = wc * wc * norm, b1 = 2.0 * b0, b2 = b0;
  const double a1 = 2.0 * (wc * wc - 1.0) * norm, a2 = (1.0 - q * wc + wc * wc) * norm;
  std::vector<double> u(n);
  double x1 = raw[0], x2 = raw[0], y1 = raw[0], y2 = raw[0];  // start at rest on the first level
  for (std::size_t i = 0; i < n; ++i) {
    const double y = b0 * raw[i] + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
    x2 = x1;
    x1 = raw[i];
    y2 = y1;
    y1 = y;
    u[i] = std::clamp(y, s.u_min, s.u_max);
  }
  return u;
}

}  // namespace

const char* ExcitationKindName(ExcitationKind kind) {
  switch (kind) {
    case ExcitationKind::kSteps: return "steps";
    case ExcitationKind::kSweep: return "sweep";
    case ExcitationKind::kRandom: return "random";
  }
  return "?";
}

ExcitationKind ParseExcitationKind(const std::string& name) {
  for (auto k : {ExcitationKind::kSteps, ExcitationKind::kSweep, ExcitationKind::kRandom})
    if (name == ExcitationKindName(k)) return k;
  throw std::invalid_argument(fmt::format("unknown excitation '{}': expected steps, sweep or random", name));
}

std::string ExcitationSettings::Explain() const {
  if (!(Finite(u_min) && Finite(u_max) && u_min < u_max))
    return fmt::format("the command range needs u_min < u_max (got [{}, {}] V)", u_min, u_max);
  switch (kind) {
    case ExcitationKind::kSteps:
      if (steps.levels.empty()) return "steps: no levels";
      for (double l : steps.levels)
        if (!Finite(l) || l < u_min || l > u_max)
          return fmt::format("steps: level {} V outside the command range [{}, {}] V", l, u_min, u_max);
      if (!(steps.hold_s > 0 && steps.reset_s > 0)) return "steps: hold_s and reset_s must be > 0";
      break;
    case ExcitationKind::kSweep:
      if (!(sweep.rate_center > 0 && sweep.rate_edge >= sweep.rate_center))
        return "sweep: need 0 < rate_center <= rate_edge [V/s]";
      if (!(sweep.settle_s >= 0 && sweep.center_halfwidth >= 0)) return "sweep: settle_s, center_halfwidth must be >= 0";
      break;
    case ExcitationKind::kRandom:
      if (!(random.duration_s > 0 && random.cutoff_hz > 0)) return "random: duration_s and cutoff_hz must be > 0";
      if (!(random.amplitude >= 0 && random.wide_amplitude >= 0)) return "random: amplitudes must be >= 0";
      if (!(random.wide_fraction >= 0 && random.wide_fraction <= 1)) return "random: wide_fraction must be in [0, 1]";
      if (!(random.hold_min_s > 0 && random.hold_max_s >= random.hold_min_s))
        return "random: need 0 < hold_min_s <= hold_max_s";
      break;
  }
  return {};
}

std::vector<double> MakeExcitation(const ExcitationSettings& s, double rate_hz) {
  if (auto why = s.Explain(); !why.empty()) throw std::invalid_argument("excitation: " + why);
  if (!(rate_hz > 0) || !Finite(rate_hz)) throw std::invalid_argument("excitation: rate_hz must be > 0");
  switch (s.kind) {
    case ExcitationKind::kSteps: return Steps(s, rate_hz);
    case ExcitationKind::kSweep: return Sweep(s, rate_hz);
    case ExcitationKind::kRandom: return Random(s, rate_hz);
  }
  return {};
}

ExcitationKind ClassifyLog(const SysidLog& log) {
  const std::size_t n = log.size();
  if (n < 2) return ExcitationKind::kRandom;
  std::size_t changes = 0, reversals = 0;
  int last_sign = 0;
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double d = log.u[k + 1] - log.u[k];
    if (std::abs(d) <= 1e-12 * std::max(1.0, std::abs(log.u[k]))) continue;
    ++changes;
    const int sign = d > 0 ? 1 : -1;
    if (last_sign != 0 && sign != last_sign) ++reversals;
    last_sign = sign;
  }
  if (changes < 0.02 * static_cast<double>(n - 1)) return ExcitationKind::kSteps;
  if (static_cast<double>(reversals) <= std::max(4.0, 0.002 * static_cast<double>(n))) return ExcitationKind::kSweep;
  return ExcitationKind::kRandom;
}

}  // namespace pneuma::sysid
