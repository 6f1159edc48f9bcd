#include "pneuma/models/joint.h"

#include <cmath>

#include "fmt/format.h"

namespace pneuma {

template <>
std::string JointParamsT<double>::Explain() const {
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  if (!pos(area)) return fmt::format("joint.area must be > 0 m^2 (got {})", area);
  if (!pos(r_p)) return fmt::format("joint.r_p must be > 0 m (got {})", r_p);
  if (!pos(l_mid)) return fmt::format("joint.l_mid must be > 0 m (got {})", l_mid);
  if (!pos(v_dead)) return fmt::format("joint.v_dead must be > 0 m^3 (got {})", v_dead);
  if (!pos(inertia)) return fmt::format("joint.inertia must be > 0 kg m^2 (got {})", inertia);
  if (!(std::isfinite(b_j) && b_j >= 0)) return fmt::format("joint.b_j must be >= 0 (got {})", b_j);
  if (!(std::isfinite(k_j) && k_j >= 0)) return fmt::format("joint.k_j must be >= 0 (got {})", k_j);
  if (!pos(th_max) || r_p * th_max >= l_mid)
    return fmt::format("joint.th_max must be > 0 and keep both chambers open (r_p*th_max < l_mid), got {}", th_max);
  return {};
}

}  // namespace pneuma
