#pragma once
// How a sample from the wire becomes the planning model's state and inputs,
// for the two layouts a controller can deploy:
//   chambers (chamber-*, hand-40): x = [p, w] per actuator, each actuator's
//     measured volume and rate held over the horizon;
//   joint (joint-1dof): x = [th, th_dot, p1, p2, w1, w2], the angle and its
//     rate estimated from the two muscles' volume sensors (docs/physics.md
//     section 8: v1 - v2 = 2 A r_p th, so dead and tube volumes cancel).
// Allocation-free: the reply path evaluates it on every STATE.
#include <memory>

#include "pneuma/models/actuator_inputs.h"
#include "pneuma/problems/ocp.h"
#include "pneuma/problems/problem_config.h"
#include "pneuma/runners/control/plant_sample.h"

namespace pneuma {

class StateMap {
 public:
  /// The map for the problem's layout; std::invalid_argument (naming the
  /// problem) for a layout no sensor set can reach.
  static std::unique_ptr<StateMap> For(const ProblemConfig& config, const Problem& problem);
  virtual ~StateMap() = default;

  int n_act() const { return n_act_; }
  /// Model state (MPa, rad) from s and the valve memory w[a] (the command
  /// each valve holds). bias[a] [MPa] is subtracted from measured pressures.
  /// Entries that depend on an actuator flagged bad in s keep their value
  /// in x (the caller's last good estimate).
  virtual void ToState(const PlantSample& s, const double* w, const double* bias, double* x) const = 0;
  /// The planning problem's exogenous inputs (per actuator: v, v_dot, p_c,
  /// p_r) from s; entries of bad actuators keep their value.
  void ToInputs(const PlantSample& s, ActuatorInputs* inputs) const;
  /// Joints whose angle the problem tracks (0 for chamber layouts).
  virtual int n_joints() const { return 0; }
  /// Joint j's estimated angle in s [rad].
  virtual double Angle(const PlantSample&, int) const { return 0.0; }

 protected:
  explicit StateMap(int n_act) : n_act_(n_act) {}
  int n_act_;
};

}  // namespace pneuma
