#include "pneuma/models/thin_plate.h"

#include <cmath>
#include <stdexcept>

#include "fmt/format.h"

namespace pneuma {

template <>
std::string GasConstantsT<double>::Explain() const {
  auto bad = [](double v) { return !(std::isfinite(v) && v > 0); };
  if (bad(kappa) || kappa <= 1.0) return fmt::format("gas.kappa must be > 1 (got {})", kappa);
  if (bad(R)) return fmt::format("gas.R must be > 0 (got {})", R);
  if (bad(M)) return fmt::format("gas.M must be > 0 (got {})", M);
  if (bad(T)) return fmt::format("gas.T must be > 0 K (got {})", T);
  if (bad(C) || C > 1.0) return fmt::format("gas.C must be in (0, 1] (got {})", C);
  if (bad(Z)) return fmt::format("gas.Z must be > 0 (got {})", Z);
  return {};
}

FlowConstants FlowConstants::FromGas(const GasConstants& gas, double delta) {
  if (auto why = gas.Explain(); !why.empty()) throw std::invalid_argument(why);
  FlowConstants c;
  const double k = gas.kappa;
  c.kappa = k;
  c.theta = std::pow((k + 1.0) / 2.0, k / (k - 1.0));
  c.alpha = gas.C * std::sqrt(2.0 * gas.M / (gas.Z * gas.R * gas.T) * k / (k - 1.0));
  c.beta = gas.C * std::sqrt(k * gas.M / (gas.Z * gas.R * gas.T) *
                             std::pow(2.0 / (k + 1.0), (k + 1.0) / (k - 1.0)));
  const double y_choke = 1.0 - 1.0 / c.theta;
  if (!(delta > 0 && delta < y_choke))
    throw std::invalid_argument(fmt::format("flow band delta must be in (0, {:.4f}) (got {})", y_choke, delta));
  c.delta = delta;
  // Match value and slope of h(y) at y = delta with h = a1*y + a3*y^3.
  const Dual<1> yd = SeedDual<1>(delta, 0);
  const Dual<1> h = SubsonicShape(k, yd);
  const double g = h.value(), dg = h.derivatives()(0);
  c.band_a3 = (dg * delta - g) / (2.0 * delta * delta * delta);
  c.band_a1 = (g - c.band_a3 * delta * delta * delta) / delta;
  return c;
}

double ExactFlow(const FlowConstants& c, double pu, double pd) {
  if (pu < pd) return -ExactFlow(c, pd, pu);
  if (pu > c.theta * pd) return c.beta * pu;
  return c.alpha * pu * SubsonicShape(c.kappa, 1.0 - pd / pu);
}

}  // namespace pneuma
