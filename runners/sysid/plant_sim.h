#pragma once
// A simple simulated thin-plate chamber that writes identification logs:
// for tests (known parameters, seeded noise) and offline trials of a plan.
// RK4 with fine substeps on ThinPlateChamber::PressureRate (docs/physics.md
// section 4), the command held over each sample interval, the chamber volume
// optionally moving (a piston v = base + area * (l_mid + l_amp sin(2 pi f t))),
// a slowly drifting supply pressure, and Gaussian noise on the logged p only.
// The log follows log_csv.h: row k holds p(t_k) (+ noise) and the command
// applied from t_k to t_{k+1}.
#include <cstdint>
#include <string>
#include <vector>

#include "pneuma/models/chamber.h"
#include "pneuma/runners/sysid/log_csv.h"

namespace pneuma::sysid {

struct PlantSimSettings {
  ThinPlateParams plant;            ///< the true chamber
  double rate_hz = 200.0;           ///< log rate [Hz]
  int substeps = 50;                ///< RK4 substeps per sample
  double volume = 5.0e-6;           ///< fixed volume [m^3] (no motion), or the base volume with motion
  bool moving = false;              ///< move the piston
  double area = 6.8e-5;             ///< piston area [m^2]
  double l_mid = 18.75e-3;          ///< [m]
  double l_amp = 10.0e-3;           ///< [m]
  double freq_hz = 0.5;             ///< [Hz]
  double p_c = 620.0e3;             ///< mean supply pressure [Pa]
  double p_c_drift = 0.0;           ///< amplitude of a sinusoidal supply drift [Pa]
  double p_c_drift_period_s = 20.0; ///< [s]
  double p_r = 101.325e3;           ///< room pressure [Pa]
  double p0 = 101.325e3;            ///< initial chamber pressure [Pa]
  double noise_pa = 500.0;          ///< std of the Gaussian noise on the logged p [Pa]
  std::uint64_t seed = 1;
};

/// Simulates the commands u (one per sample) and returns the log (u.size() rows).
SysidLog SimulatePlantLog(const PlantSimSettings& settings, const std::vector<double>& u, const std::string& source);

}  // namespace pneuma::sysid
