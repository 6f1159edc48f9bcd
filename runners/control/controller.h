#pragma once
// The controller interface the real-time loop talks to: a non-blocking reply
// path and, beside it, an optional planner fed with the newest sample.
#include <cstdint>
#include <string>

#include "pneuma/runners/control/plant_sample.h"

namespace pneuma {

class ReferenceStream;  // runners/control/streamed_reference.h

struct PlannerStats {
  uint64_t plans = 0, failures = 0, overruns = 0;  ///< overrun: a plan took longer than dt
  uint64_t last_iterations = 0;
  uint64_t target_change_plans = 0;  ///< of plans: at once on a streamed target change
  double last_plan_s = 0;
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual std::string name() const = 0;
  virtual int n_act() const = 0;
  virtual double u_safe() const = 0;
  /// A new run began (new HELLO): forget plans and integrators.
  virtual void Reset() = 0;
  /// Hands the newest sample to the planner (never blocks). The loops offer
  /// a sample after answering it (s.answered), so the planner can plan from
  /// the state the valves will have reached when its policy is first used.
  virtual void Offer(const PlantSample& s) = 0;
  /// Plans from s on the calling thread (lockstep simulations, tests): for s
  /// itself when it is not yet answered, else for the tick after it.
  virtual void PlanNow(const PlantSample& s) = 0;
  /// The commands for s, from the current policy; never blocks or allocates.
  virtual ReplyOutcome Reply(const PlantSample& s, uint64_t now_ns, double* u) = 0;
  /// Desired pressure of actuator a at time t [Pa] (for logs and metrics);
  /// NaN when the problem tracks something else (the joint's angle).
  virtual double DesiredPressure(int a, double t) const = 0;
  /// Joints whose angle the controller tracks (joint problems), and joint
  /// j's estimated and desired angle at s [rad] (for logs and metrics).
  virtual int n_joints() const { return 0; }
  virtual void Angle(int, const PlantSample&, double& th, double& th_des) const { th = th_des = 0; }
  /// Streamed targets (docs/reference-channel.md): empty when this
  /// controller can track a ReferenceStream, else why not (for the CLI).
  virtual std::string StreamRefusal() const { return name() + " cannot follow a streamed reference"; }
  /// Track `stream` (not owned; outlives the controller's use): once its
  /// target is active it replaces the problem's pressure references, at
  /// every node of every plan and in DesiredPressure. Before StartPlanner.
  virtual void UseStream(ReferenceStream*) {}
  virtual void StartPlanner() {}
  virtual void StopPlanner() {}
  virtual PlannerStats planner_stats() const { return {}; }
};

}  // namespace pneuma
