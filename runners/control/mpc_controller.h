#pragma once
// Model predictive control over the wire protocol's samples: a planner that
// re-solves the receding-horizon problem from the newest sample (warm-started
// from the shifted previous solution) and a reply path that evaluates the
// newest policy. The two meet only in lock-free triple buffers.
#include <atomic>
#include <memory>
#include <thread>
#include <vector>

#include "pneuma/problems/ocp.h"
#include "pneuma/problems/problem_config.h"
#include "pneuma/runners/control/adaptation_channel.h"
#include "pneuma/runners/control/controller.h"
#include "pneuma/runners/control/state_map.h"
#include "pneuma/runners/control/streamed_reference.h"
#include "pneuma/runners/control/triple_buffer.h"
#include "pneuma/solvers/policy.h"
#include "pneuma/solvers/solver.h"

namespace pneuma {

struct MpcSettings {
  double feedback = 0.2;    ///< scale of the local feedback gains (the paper's ~20 %)
  int iterations = 10;      ///< solver iterations per planner update
  /// Relative cost tolerance of a planner update (relative, as every DDP
  /// stopping test, to the part of J the controls can change). The solvers'
  /// offline default (1e-9) over-solves a plan that the next tick replaces
  /// (docs/lab-notes.md, "Figures behind design choices").
  double tolerance = 1e-4;
  double u_safe = -1.0;     ///< safe command (vent) [V]
  /// Offset-free tracking: gain of the per-actuator output-disturbance
  /// estimate b (p_plant = p_model + b) updated from the one-step prediction
  /// error each plan; the planner then tracks p_des - b from p_meas - b.
  /// 0 disables it (the default; docs/lab-notes.md has what it measured). [-], per plan
  double disturbance_gain = 0.0;
  /// Delay compensation: a plan from an answered sample (the asynchronous
  /// planner's case: its policy is first used at the next STATE) starts one
  /// tick later, from the state the model predicts under the command sent
  /// for the sample. Without it the policy's first node assumes a command
  /// that was never applied, and the one-tick mismatch feeds a pressure
  /// oscillation (docs/lab-notes.md).
  bool plan_ahead = true;
};

class MpcController final : public Controller {
 public:
  /// Throws std::invalid_argument when no sensor set reaches the problem's
  /// state (see StateMap: chamber blocks [p, w] per actuator, or the joint).
  MpcController(const ProblemConfig& config, std::unique_ptr<Solver> solver, MpcSettings settings);
  ~MpcController() override;

  std::string name() const override { return "mpc/" + solver_->name(); }
  int n_act() const override { return n_act_; }
  double u_safe() const override { return settings_.u_safe; }
  void Reset() override;
  void Offer(const PlantSample& s) override;
  void PlanNow(const PlantSample& s) override;
  ReplyOutcome Reply(const PlantSample& s, uint64_t now_ns, double* u) override;
  double DesiredPressure(int a, double t) const override;
  int n_joints() const override { return state_map_->n_joints(); }
  void Angle(int j, const PlantSample& s, double& th, double& th_des) const override;
  std::string StreamRefusal() const override;
  void UseStream(ReferenceStream* stream) override { stream_ = stream; }
  void StartPlanner() override;
  void StopPlanner() override;
  PlannerStats planner_stats() const override;

  /// For tests: make the next plans throw or return NaN (fault injection).
  enum class Fault { kNone, kThrow, kNan };
  void InjectPlannerFault(Fault f) { fault_.store(f); }

  /// Online adaptation (docs/adaptation.md): empty when this problem's
  /// planning model can swap per-actuator parametric constants, else why
  /// not. AttachAdaptation before StartPlanner: the reply path then pushes
  /// every answered sample into ch, and each planner update starts by taking
  /// the newest constants ch published (a copy, no allocation).
  std::string AdaptRefusal() const;
  void AttachAdaptation(AdaptationChannel* ch) { adapt_ = ch; }
  /// The constants actuator a's planning model uses now (planner thread, or before it starts).
  const ParametricParams& PlanningConstants(int a) const { return *swappable_[a]; }
  /// Constant sets the planner has taken from the channel.
  uint64_t constants_swaps() const { return constants_swaps_.load(); }

  const Problem& problem() const { return problem_; }
  /// The planner's last solve (benchmarks and tests compare planners with it).
  const SolveResult& last_solve() const { return solver_->last_result(); }

 private:
  // One planner update, in its steps.
  void Plan(const PlantSample& s);
  void DropStateAfterReset();                       // after Reset(): no warm start, no estimate
  void TakeAdaptedConstants();                      // the newest published constants, if any
  void UpdateDisturbanceEstimate(const PlantSample& s);
  double PrepareHorizon(const PlantSample& s);      // x0, inputs, references; returns the plan's t0
  const Trajectory* ShiftedWarmStart(double t_plan);  // nullptr when none applies
  bool SolveAndPublish(const PlantSample& s, double t_plan, const Trajectory* warm);
  void ShiftReferences();
  void WriteStreamedReferences(const StreamedTarget& target);
  void PlannerLoop();
  bool TargetChangedSincePlan() const;

  Problem problem_;
  ReferenceStream* stream_ = nullptr;  // commander's targets (not owned), or none
  std::unique_ptr<StateMap> state_map_;
  std::unique_ptr<Solver> solver_;
  MpcSettings settings_;
  int n_act_ = 0;
  // Planner state.
  Trajectory warm_;
  bool have_warm_ = false;
  double warm_t0_ = 0;
  uint64_t planned_reference_ = 0;  // the streamed target's stamp of the plan being made
  Eigen::VectorXd x0_;
  std::vector<ActuatorInputs> inputs_;
  // Output-disturbance estimate (MPa) and the one-step prediction it uses.
  std::array<std::atomic<double>, kMaxActuators> bias_;
  Eigen::VectorXd predicted_, last_x_model_, last_u_plan_;
  Eigen::VectorXd u_answered_, x_ahead_;  // plan_ahead: the command sent, the state it leads to
  bool have_prediction_ = false;
  double prediction_t_ = 0;
  std::unique_ptr<DynamicsData> predict_data_;
  TripleBuffer<Policy> policies_;
  TripleBuffer<PlantSample> samples_;
  std::atomic<bool> running_{false};
  std::thread planner_;
  std::atomic<Fault> fault_{Fault::kNone};
  std::atomic<uint64_t> plans_{0}, failures_{0}, overruns_{0}, last_iterations_{0};
  std::atomic<uint64_t> replans_{0};  // of plans_: at once on a target change, from the last sample
  std::atomic<double> last_plan_s_{0};
  std::atomic<uint64_t> reset_generation_{0};
  uint64_t planner_generation_ = 0;
  // Reply-path state: the last command sent per actuator is the valve memory w.
  std::array<std::atomic<double>, kMaxActuators> last_u_;
  uint64_t last_policy_stamp_ = 0;
  std::array<double, 2 * kMaxActuators> x_scratch_{};
  // Plain copies of last_u_ and bias_ for the state map, one set per thread.
  std::array<double, kMaxActuators> w_plan_{}, bias_plan_{}, w_reply_{}, bias_reply_{};
  // Online adaptation: the channel (not owned) and each actuator's swappable constants.
  AdaptationChannel* adapt_ = nullptr;
  std::array<ParametricParams*, kMaxActuators> swappable_{};
  std::array<double, kMaxActuators> pdes_reply_{};
  uint64_t constants_version_ = 0;
  std::atomic<uint64_t> constants_swaps_{0};
};

}  // namespace pneuma
