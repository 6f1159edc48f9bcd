#include "pneuma/models/parametric.h"

#include <cmath>

#include "fmt/format.h"

namespace pneuma {

template <>
std::string ParametricParamsT<double>::Explain(double u_min, double u_max) const {
  const double all[] = {c2, c3, c4, c5, c6, c7, c8, c9, cg};
  for (double v : all)
    if (!std::isfinite(v)) return "params: every constant must be finite";
  if (!(cg > 0)) return fmt::format("params.cg must be > 0 V (got {})", cg);
  if (c6 < 0) return fmt::format("params.c6 must be >= 0 (got {})", c6);
  if (c3 < 0) return fmt::format("params.c3 must be >= 0 so the steady state rises with u (got {})", c3);
  if (c4 < 0) return fmt::format("params.c4 must be >= 0 so the steady state rises with u (got {})", c4);
  // r(u) is convex in u (c7 >= 0) or concave (c7 < 0); check its minimum over
  // the range: the endpoints and the interior stationary point.
  double worst = std::min(RelaxationRate(*this, u_min), RelaxationRate(*this, u_max));
  if (std::abs(c8) < 1.0) {
    // d/dut [sqrt(ut^2+cg^2) + c8 ut] = 0  ->  ut = -c8 cg / sqrt(1 - c8^2)
    const double u_star = c2 - c8 * cg / std::sqrt(1.0 - c8 * c8);
    if (u_star > u_min && u_star < u_max) worst = std::min(worst, RelaxationRate(*this, u_star));
  }
  if (!(worst > 0))
    return fmt::format("params.c7/c8/c9/cg: the rate r(u) must stay > 0 over u in [{}, {}] V; its minimum is {:.4g} 1/s", u_min, u_max,
                       worst);
  return {};
}

}  // namespace pneuma
