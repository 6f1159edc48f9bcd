#pragma once
// Schedules of the exogenous inputs (v, v_dot, p_c, p_r) per actuator over time.
#include <memory>
#include <vector>

#include "pneuma/models/actuator_inputs.h"

namespace pneuma {

class ExogenousProfile {
 public:
  virtual ~ExogenousProfile() = default;
  virtual int n_act() const = 0;
  /// Inputs of every actuator at time t [s]: writes n_act() entries.
  virtual void At(double t, ActuatorInputs* out) const = 0;
};

/// The same inputs at every time (a volume-locked chamber, fixed supply).
std::shared_ptr<const ExogenousProfile> MakeConstantInputs(std::vector<ActuatorInputs> inputs);

/// A chamber whose length follows l(t) = l_mid + l_amp sin(2 pi f t):
/// v = v_base + area*l, v_dot = area*l'(t) (the `muscle-moving` problem).
std::shared_ptr<const ExogenousProfile> MakeMovingChamber(double v_base, double area, double l_mid, double l_amp,
                                                          double freq_hz, double p_c, double p_r);

}  // namespace pneuma
