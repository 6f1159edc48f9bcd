#include "pneuma/runners/sysid/plant_sim.h"

#include <cmath>
#include <random>
#include <stdexcept>

#include "pneuma/models/rk4.h"

namespace pneuma::sysid {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

SysidLog SimulatePlantLog(const PlantSimSettings& s, const std::vector<double>& u, const std::string& source) {
  if (!(s.rate_hz > 0) || s.substeps < 1) throw std::invalid_argument("plant sim: rate_hz > 0 and substeps >= 1 needed");
  const ThinPlateChamber chamber(s.plant);
  const double dt = 1.0 / s.rate_hz, h = dt / s.substeps;
  const double w = 2.0 * kPi * s.freq_hz;
  const auto inputs = [&](double t) {
    ActuatorInputs in;
    in.p_r = s.p_r;
    in.p_c = s.p_c + s.p_c_drift * std::sin(2.0 * kPi * t / s.p_c_drift_period_s);
    if (s.moving) {
      in.v = s.volume + s.area * (s.l_mid + s.l_amp * std::sin(w * t));
      in.v_dot = s.area * s.l_amp * w * std::cos(w * t);
    } else {
      in.v = s.volume;
      in.v_dot = 0.0;
    }
    return in;
  };
  std::mt19937_64 rng(s.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  SysidLog log;
  log.source = source;
  log.Reserve(u.size());
  double p = s.p0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    const double t = static_cast<double>(k) * dt;
    const ActuatorInputs now = inputs(t);
    log.Append(t, u[k], p + s.noise_pa * noise(rng), now.v, now.v_dot, now.p_c, now.p_r);
    for (int j = 0; j < s.substeps; ++j) {  // RK4, the command held, the inputs continuous
      const double ts = t + j * h;
      const auto rate = [&](double since, const double* q, double* q_dot) {
        *q_dot = chamber.PressureRate(*q, u[k], inputs(ts + since));
        return true;
      };
      double k1, k2, k3, k4, pt;
      Rk4StepTimed(rate, 1, &p, h, Rk4Scratch<double>{&k1, &k2, &k3, &k4, &pt});
    }
    if (!std::isfinite(p) || p <= 0) throw std::runtime_error("plant sim: the pressure left the physical range");
  }
  return log;
}

}  // namespace pneuma::sysid
