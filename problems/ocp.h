#pragma once
// The discrete optimal-control problem of docs/problem-files.md, "The optimal-control problem":
//   min sum_k l(x_k, u_k, k) + l_f(x_N)  s.t.  x_{k+1} = F(x_k, u_k, k),
//   u_min <= u_k <= u_max,  g(x_k, u_k, k) <= 0.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "pneuma/problems/constraints.h"
#include "pneuma/problems/cost.h"
#include "pneuma/problems/dynamics.h"
#include "pneuma/problems/exogenous.h"
#include "pneuma/problems/reference.h"
#include "pneuma/problems/stacked.h"

namespace pneuma {

/// A state/control trajectory: xs has N+1 entries, us has N.
struct Trajectory {
  std::vector<Eigen::VectorXd> xs, us;
  void Resize(int N, int nx, int nu);
  int N() const { return static_cast<int>(us.size()); }
};

/// One problem instance. Data (x0, inputs, reference samples) is plain and
/// mutable so a receding-horizon runner can update it in place; models
/// (dynamics, cost, constraints) are shared and const.
struct Problem {
  std::string name;
  std::string description;
  int N = 0;         ///< number of stages
  double dt = 0;     ///< step [s]
  double t0 = 0;     ///< time of node 0 [s]
  Eigen::VectorXd x0;
  Eigen::VectorXd u_min, u_max;
  std::shared_ptr<const Dynamics> dynamics;
  std::shared_ptr<const Cost> cost;
  std::vector<std::shared_ptr<const PathConstraint>> constraints;

  /// Sources of the per-node data below; SetStartTime() samples them.
  std::vector<std::shared_ptr<const Reference>> references;  ///< cost->n_ref() channels
  std::shared_ptr<const ExogenousProfile> exogenous;         ///< dynamics->n_exo() actuators
  /// Samples: exo[(k * n_exo) + a] and ref[(k * n_ref) + j] for nodes k = 0..N.
  std::vector<ActuatorInputs> exo;
  std::vector<double> ref;

  /// For reports: state indices that are chamber pressures (MPa), and for
  /// each the reference channel holding its desired pressure (-1: none).
  std::vector<int> pressure_index;
  std::vector<int> pressure_ref_index;
  /// For reports: state indices that are joint angles (rad), each with its reference channel.
  std::vector<int> angle_index;
  std::vector<int> angle_ref_index;

  /// Independent blocks this problem is the stack of (empty: not separable).
  /// Each block is a full problem over its own slice of x, u, exo and ref.
  std::vector<Problem> blocks;
  /// Where each block sits in the stacked vectors (set with blocks by StackBlocks).
  BlockLayout block_layout;

  int nx() const { return dynamics->nx(); }
  int nu() const { return dynamics->nu(); }
  int n_exo() const { return dynamics->n_exo(); }
  int n_ref() const { return cost->n_ref(); }
  bool separable() const { return !blocks.empty(); }

  StageView View(int k) const;
  /// Moves the horizon to start at t0 and re-samples references and inputs
  /// (and those of every block). Allocation-free once sized.
  void SetStartTime(double t0);
  /// Same, with the inputs held at `held` (n_exo() entries) instead of sampled:
  /// SetStartTime + HoldInputs in one pass (the MPC planner's per-tick update).
  void SetStartTime(double t0, const ActuatorInputs* held);
  /// Same result as SetStartTime(t0, held) (to rounding of the sample
  /// times), cheaper for a receding horizon: when t0 is 1..N whole steps
  /// after the current start, the overlapping nodes' reference samples move
  /// forward and only the new tail is sampled (inputs: every node, as
  /// SetStartTime). So ref must hold the samples of the current start (not
  /// edited since); otherwise call SetStartTime.
  void AdvanceStartTime(double t0, const ActuatorInputs* held);
  /// Sets x0, and each block's slice of it. Allocation-free.
  void SetInitialState(ConstVec x);
  /// Holds measured inputs over the whole horizon: inputs[a] for actuator a
  /// (n_exo() entries) at every node, blocks included. Allocation-free.
  void HoldInputs(const ActuatorInputs* inputs);
  /// Sizes exo/ref for N and samples them at t0.
  void Resample();
  /// Empty when the problem is well-formed, else a readable reason.
  std::string Explain() const;

  /// Total cost J of a trajectory (spec section 1).
  double Evaluate(const Trajectory& traj) const;
  /// xs = rollout of us from x0 through F.
  void Rollout(Trajectory& traj, DynamicsData& data) const;
  /// Largest violation of the bounds and path constraints (0 when feasible).
  double MaxViolation(const Trajectory& traj) const;
  /// Total number of path-constraint rows over the horizon.
  int ConstraintRows() const;

 private:
  /// SetStartTime (reuse false) and AdvanceStartTime (reuse true).
  void MoveStart(double start, const ActuatorInputs* held, bool reuse);
  void GatherBlockSamples();  ///< the blocks' exo/ref into the stacked arrays
  void SampleNodes(int first_ref, const ActuatorInputs* held);
};

/// Stacks independent problems into one dense problem that keeps them as blocks.
Problem StackBlocks(std::string name, std::vector<Problem> blocks);

}  // namespace pneuma
