#include "pneuma/models/chamber.h"

#include <cmath>
#include <stdexcept>

#include "fmt/format.h"
#include "pneuma/models/rk4.h"

namespace pneuma {

template <>
std::string ValveParamsT<double>::Explain() const {
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  if (!pos(a_max)) return fmt::format("valve.a_max must be > 0 m^2 (got {})", a_max);
  if (!pos(a_leak)) return fmt::format("valve.a_leak must be > 0 m^2 (got {})", a_leak);
  if (!pos(b)) return fmt::format("valve.b must be > 0 (got {})", b);
  if (!pos(k)) return fmt::format("valve.k must be > 0 1/V (got {})", k);
  if (!std::isfinite(u0)) return fmt::format("valve.u0 must be finite (got {})", u0);
  return {};
}

template <>
std::string ThinPlateParamsT<double>::Explain() const {
  if (auto why = gas.Explain(); !why.empty()) return why;
  if (auto why = valve.Explain(); !why.empty()) return why;
  if (!(std::isfinite(a_seal) && a_seal >= 0)) return fmt::format("a_seal must be >= 0 m^2 (got {})", a_seal);
  // The band must sit inside the subsonic branch: the same bound FlowConstants::FromGas enforces.
  const double k = gas.kappa, y_choke = 1.0 - 1.0 / std::pow((k + 1.0) / 2.0, k / (k - 1.0));
  if (!(std::isfinite(delta) && delta > 0 && delta < y_choke))
    return fmt::format("delta must be in (0, {:.4f}) (got {})", y_choke, delta);
  return {};
}

ChamberGas ChamberGas::FromGas(const GasConstants& gas, double delta) {
  ChamberGas g;
  g.flow = FlowConstants::FromGas(gas, delta);
  g.kappa = gas.kappa;
  g.gain = gas.kappa * gas.SpecificGasConstant() * gas.T;
  return g;
}

double ChamberStiffestRate(const ChamberGas& g, double area, double v) {
  return g.gain / v * area * g.flow.alpha * g.flow.band_a1;
}

double ThinPlateRk4StableSubstep(const ThinPlateParams& params, double v_min) {
  const ChamberGas g = ChamberGas::FromGas(params.gas, params.delta);
  const double a_open = params.valve.a_max + params.valve.a_leak + params.a_seal;
  return kRk4RealStabilityLimit / ChamberStiffestRate(g, a_open, v_min);
}

ThinPlateChamber::ThinPlateChamber(const ThinPlateParams& params) : params_(params) {
  if (auto why = params.Explain(); !why.empty()) throw std::invalid_argument(why);
  gas_ = ChamberGas::FromGas(params.gas, params.delta);
}

}  // namespace pneuma
