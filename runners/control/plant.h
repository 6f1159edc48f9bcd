#pragma once
// A plant a controller can be run against in simulated time: the planning
// model itself (labelled so) or the simulated rig.
#include <memory>
#include <string>

#include "pneuma/problems/ocp.h"
#include "pneuma/problems/problem_config.h"
#include "pneuma/runners/control/plant_sample.h"

namespace pneuma {

class Plant {
 public:
  virtual ~Plant() = default;
  virtual std::string label() const = 0;  ///< "planning_model" or "simulated_rig"
  virtual int n_act() const = 0;
  virtual double dt() const = 0;          ///< tick [s]
  virtual void Sample(PlantSample& s) = 0;
  /// Holds u (V) for one tick and advances.
  virtual void Apply(const double* u) = 0;
};

/// The problem's own discrete map F driven with its true exogenous schedule.
std::unique_ptr<Plant> MakeModelPlant(const ProblemConfig& config);

}  // namespace pneuma
