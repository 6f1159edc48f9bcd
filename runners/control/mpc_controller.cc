#include "pneuma/runners/control/mpc_controller.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "fmt/format.h"
#include "pneuma/common/latency_stats.h"
#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/chamber_dynamics.h"

namespace pneuma {
namespace {

double Seconds() { return MonoSeconds(); }

}  // namespace

MpcController::MpcController(const ProblemConfig& config, std::unique_ptr<Solver> solver, MpcSettings settings)
    : problem_(BuildProblem(config)),
      state_map_(StateMap::For(config, problem_)),
      solver_(std::move(solver)),
      settings_(settings) {
  n_act_ = state_map_->n_act();
  if (!(settings_.feedback >= 0 && settings_.feedback <= 1))
    throw std::invalid_argument("--feedback: expected a scale in [0, 1]");
  if (settings_.iterations < 1) throw std::invalid_argument("--iterations: expected >= 1");
  if (!(settings_.tolerance > 0)) throw std::invalid_argument("--tolerance: expected a relative tolerance > 0");
  solver_->Set("max_iterations", std::to_string(settings_.iterations));
  solver_->Set("tolerance", fmt::format("{}", settings_.tolerance));
  solver_->Setup(problem_, problem_.N);
  warm_.Resize(problem_.N, problem_.nx(), problem_.nu());
  x0_ = problem_.x0;  // the estimate an actuator flagged bad keeps until it is good again
  inputs_.assign(n_act_, ActuatorInputs{});
  policies_.ForEach([&](Policy& p) { p.Resize(problem_.N, problem_); });
  for (auto& u : last_u_) u.store(settings_.u_safe);
  for (auto& b : bias_) b.store(0.0);
  predicted_.setZero(problem_.nx());
  last_x_model_.setZero(problem_.nx());
  last_u_plan_.setZero(problem_.nu());
  u_answered_.setZero(problem_.nu());
  x_ahead_.setZero(problem_.nx());
  predict_data_ = problem_.dynamics->CreateData();
  for (int a = 0; a < n_act_; ++a) {
    const Dynamics* d = problem_.separable() ? problem_.blocks[a].dynamics.get()
                        : n_act_ == 1           ? problem_.dynamics.get()
                                                : nullptr;
    swappable_[a] = d ? SwappableParametricParams(*d) : nullptr;
  }
  if (!(settings_.disturbance_gain >= 0 && settings_.disturbance_gain <= 1))
    throw std::invalid_argument("disturbance gain: expected a value in [0, 1]");
  if (settings_.disturbance_gain > 0 && state_map_->n_joints() > 0)
    throw std::invalid_argument(problem_.name + ": the disturbance estimate shifts pressure references; "
                                "this problem tracks a joint angle (use --disturbance-gain 0)");
}

MpcController::~MpcController() { StopPlanner(); }

void MpcController::Reset() {
  // The planner notices the generation change and drops its warm start; the
  // reply path answers safe values until a plan from the new run arrives.
  reset_generation_.fetch_add(1);
  for (auto& u : last_u_) u.store(settings_.u_safe);
  last_policy_stamp_ = 0;
}

void MpcController::Offer(const PlantSample& s) {
  samples_.WriteSlot() = s;
  samples_.Publish();
}

void MpcController::PlanNow(const PlantSample& s) { Plan(s); }

void MpcController::Plan(const PlantSample& s) {
  const double start = Seconds();
  DropStateAfterReset();
  TakeAdaptedConstants();
  UpdateDisturbanceEstimate(s);
  const double t_plan = PrepareHorizon(s);
  const bool ok = SolveAndPublish(s, t_plan, ShiftedWarmStart(t_plan));
  if (!ok) {
    failures_.fetch_add(1);
    have_warm_ = false;
  }
  plans_.fetch_add(1);
  const double took = Seconds() - start;
  last_plan_s_.store(took);
  if (took > problem_.dt) overruns_.fetch_add(1);
}

void MpcController::DropStateAfterReset() {
  const uint64_t generation = reset_generation_.load();
  if (generation == planner_generation_) return;
  planner_generation_ = generation;
  have_warm_ = false;
  have_prediction_ = false;
  for (auto& b : bias_) b.store(0.0);
  Policy& slot = policies_.WriteSlot();
  slot.Clear();
  policies_.Publish();
}

void MpcController::TakeAdaptedConstants() {
  if (!adapt_ || !adapt_->constants().HasFresh()) return;
  const AdaptedConstants& set = adapt_->constants().Read();
  if (set.version == constants_version_ || set.n_act != n_act_) return;
  constants_version_ = set.version;
  for (int a = 0; a < n_act_; ++a) *swappable_[a] = set.c[a];
  constants_swaps_.fetch_add(1);
}

std::string MpcController::AdaptRefusal() const {
  for (int a = 0; a < n_act_; ++a)
    if (!swappable_[a])
      return fmt::format("problem '{}': online adaptation refits parametric chamber models, one per actuator; "
                         "actuator {} is planned with another model (thin-plate or the joint)",
                         problem_.name, a);
  return "";
}

void MpcController::UpdateDisturbanceEstimate(const PlantSample& s) {
  // Innovation of the model's one-step prediction from the previous plan's
  // state under the command actually sent since then.
  const double gain = settings_.disturbance_gain;
  if (!(gain > 0 && have_prediction_ && std::abs(s.t - prediction_t_ - problem_.dt) < 0.5 * problem_.dt)) return;
  for (int a = 0; a < n_act_; ++a) last_u_plan_[a] = last_u_[a].load();
  problem_.dynamics->Step(problem_.View(0), last_x_model_, last_u_plan_, predicted_, *predict_data_);
  for (int a = 0; a < n_act_; ++a) {
    if ((s.bad_mask >> a) & 1u) continue;
    const double innovation = s.p[a] * 1e-6 - bias_[a].load() - predicted_[problem_.pressure_index[a]];
    if (std::isfinite(innovation)) bias_[a].store(bias_[a].load() + gain * innovation);
  }
}

double MpcController::PrepareHorizon(const PlantSample& s) {
  // x0 (model coordinates) from the measurement and the command last sent;
  // inputs held over the horizon.
  for (int a = 0; a < n_act_; ++a) {
    w_plan_[a] = last_u_[a].load();
    bias_plan_[a] = bias_[a].load();
  }
  state_map_->ToState(s, w_plan_.data(), bias_plan_.data(), x0_.data());
  state_map_->ToInputs(s, inputs_.data());
  // The horizon starts where the policy will first be used: at the sample
  // itself, or (answered sample, plan_ahead) one tick later.
  const bool ahead = settings_.plan_ahead && s.answered;
  const double t_plan = ahead ? s.t + problem_.dt : s.t;
  // Receding horizon: reuse the overlapping reference samples, unless the
  // offset-free shift edited them last time.
  // A streamed target (once active) overwrites the pressure references at
  // every node, so the reuse of the last samples does not apply.
  const bool offset_free = settings_.disturbance_gain > 0;
  const StreamedTarget* target = stream_ ? &stream_->ForPlanner() : nullptr;
  const bool streamed = target && target->active();
  if (offset_free || streamed) problem_.SetStartTime(t_plan, inputs_.data());
  else problem_.AdvanceStartTime(t_plan, inputs_.data());
  if (streamed) WriteStreamedReferences(*target);
  planned_reference_ = streamed ? target->stamp : 0;
  last_x_model_ = x0_;
  prediction_t_ = s.t;
  have_prediction_ = x0_.allFinite();
  if (ahead) {
    // The valves hold the command sent for s until the next sample; the
    // inputs are held over the horizon, so stage 0's view serves for s too.
    for (int a = 0; a < n_act_; ++a) u_answered_[a] = s.u_answered[a];
    problem_.dynamics->Step(problem_.View(0), x0_, u_answered_, x_ahead_, *predict_data_);
    x0_ = x_ahead_;
  }
  problem_.SetInitialState(x0_);
  if (offset_free) ShiftReferences();
  return t_plan;
}

const Trajectory* MpcController::ShiftedWarmStart(double t_plan) {
  // The previous solution shifted by the elapsed whole steps.
  if (!have_warm_) return nullptr;
  const int shift = std::max(0, static_cast<int>(std::lround((t_plan - warm_t0_) / problem_.dt)));
  const int N = problem_.N;
  if (shift >= N) return nullptr;
  for (int k = 0; k < N; ++k) warm_.us[k] = warm_.us[std::min(k + shift, N - 1)];
  return &warm_;
}

bool MpcController::SolveAndPublish(const PlantSample& s, double t_plan, const Trajectory* warm) {
  try {
    if (fault_.load() == Fault::kThrow) throw std::runtime_error("injected planner fault");
    const SolveResult& r = solver_->Solve(problem_, warm);
    const bool finite = std::isfinite(r.cost) && (fault_.load() != Fault::kNan);
    const bool ok = finite && (IsSuccess(r.status) || r.status == SolveStatus::kMaxIterations ||
                               r.status == SolveStatus::kTimeLimit);
    last_iterations_.store(r.iterations);
    if (!ok) return false;
    for (int k = 0; k < problem_.N; ++k) warm_.us[k] = r.traj.us[k];
    warm_t0_ = t_plan;
    have_warm_ = true;
    Policy& slot = policies_.WriteSlot();
    slot.Assign(r, problem_.N, t_plan, problem_.dt, s.received_ns);
    slot.MarkReady(static_cast<uint64_t>(MonoNs()));  // the UDP loop's received_ns clock
    slot.SetSourceTag(planned_reference_);
    policies_.Publish();
    return true;
  } catch (const std::exception&) {
    return false;  // the last good policy stays in use until it runs out
  }
}

ReplyOutcome MpcController::Reply(const PlantSample& s, uint64_t now_ns, double* u) {
  ReplyOutcome out;
  const Policy& policy = policies_.Read();
  bool usable = policy.valid();
  if (usable) {
    for (int a = 0; a < n_act_; ++a) {
      w_reply_[a] = last_u_[a].load();
      bias_reply_[a] = bias_[a].load();
    }
    state_map_->ToState(s, w_reply_.data(), bias_reply_.data(), x_scratch_.data());  // model coordinates, as the plan
    const bool inside = policy.Action(s.t, x_scratch_.data(), settings_.feedback, u);
    if (!inside) {
      out.flags |= kReplyPastHorizon;
      usable = false;  // a policy past its horizon is stale: vent
    }
    out.policy_age_ns = now_ns > policy.stamp_ns() ? now_ns - policy.stamp_ns() : 0;
    out.reference_stamp = policy.source_tag();
    if (policy.stamp_ns() != last_policy_stamp_) {
      last_policy_stamp_ = policy.stamp_ns();
      out.first_use_of_policy = true;
      out.policy_first_use_age_ns = out.policy_age_ns;
      out.policy_lag_ns = policy.ready_ns() > policy.stamp_ns() ? policy.ready_ns() - policy.stamp_ns() : 0;
    }
  }
  for (int a = 0; a < n_act_; ++a) {
    const bool bad = (s.bad_mask >> a) & 1u;
    if (!usable || bad || !std::isfinite(u[a])) {
      u[a] = settings_.u_safe;
      out.flags |= kReplySafe;
    } else {
      u[a] = std::clamp(u[a], problem_.u_min[a], problem_.u_max[a]);
    }
    last_u_[a].store(u[a]);
  }
  if (adapt_) {
    for (int a = 0; a < n_act_; ++a) pdes_reply_[a] = DesiredPressure(a, s.t);
    adapt_->Push(s, u, pdes_reply_.data());
  }
  return out;
}

// Tracking p_des with the plant means tracking p_des - b with the model.
void MpcController::ShiftReferences() {
  auto shift = [&](Problem& p, int first_actuator) {
    const int nr = p.n_ref();
    for (int k = 0; k <= p.N; ++k)
      for (int j = 0; j < nr; ++j) p.ref[static_cast<size_t>(k) * nr + j] -= bias_[first_actuator + j].load();
  };
  if (problem_.separable()) {
    for (int a = 0; a < n_act_; ++a) shift(problem_.blocks[a], a);
  }
  shift(problem_, 0);
}

// The commander's target at each node, in the model's unit (MPa), into the
// stacked samples and (separable problems) each actuator's block.
void MpcController::WriteStreamedReferences(const StreamedTarget& target) {
  const int nr = problem_.n_ref();
  for (int k = 0; k <= problem_.N; ++k) {
    const double t = problem_.t0 + k * problem_.dt;
    for (int a = 0; a < n_act_; ++a) {
      const double p = target.At(a, t) * 1e-6;
      problem_.ref[static_cast<size_t>(k) * nr + problem_.pressure_ref_index[a]] = p;
      if (!problem_.separable()) continue;
      Problem& b = problem_.blocks[a];
      b.ref[static_cast<size_t>(k) * b.n_ref() + b.pressure_ref_index[0]] = p;
    }
  }
}

std::string MpcController::StreamRefusal() const {
  if (state_map_->n_joints() > 0)
    return fmt::format("problem '{}' tracks a joint angle, and a streamed reference sets chamber pressures; "
                       "use a pressure-tracking problem (docs/reference-channel.md, \"Joint problems\")",
                       problem_.name);
  for (int a = 0; a < n_act_; ++a)
    if (problem_.pressure_ref_index[a] < 0 ||
        (problem_.separable() && problem_.blocks[a].pressure_ref_index[0] < 0))
      return fmt::format("problem '{}' has no pressure reference for actuator {}", problem_.name, a);
  return "";
}

double MpcController::DesiredPressure(int a, double t) const {
  if (stream_) {
    const StreamedTarget& target = stream_->ForReplies();  // the reply thread's reader
    if (target.active()) return target.At(a, t);
  }
  const Problem& p = problem_.separable() ? problem_.blocks[a] : problem_;
  const int channel = problem_.separable() ? p.pressure_ref_index[0] : p.pressure_ref_index[a];
  return channel < 0 ? std::nan("") : p.references[channel]->At(t) * 1e6;
}

void MpcController::Angle(int, const PlantSample& s, double& th, double& th_des) const {
  th = state_map_->Angle(s, 0);
  th_des = problem_.references[0]->At(s.t);  // the joint problem's one reference: the angle [rad]
}

void MpcController::StartPlanner() {
  if (running_.exchange(true)) return;
  planner_ = std::thread([this] { PlannerLoop(); });
}

void MpcController::StopPlanner() {
  if (!running_.exchange(false)) return;
  if (planner_.joinable()) planner_.join();
}

void MpcController::PlannerLoop() {
  uint64_t sample_generation = 0;
  bool have_sample = false;
  while (running_.load()) {
    if (samples_.HasFresh()) {
      sample_generation = reset_generation_.load();
      have_sample = true;
      Plan(samples_.Read());
      continue;
    }
    // A target change: replan at once from the newest sample (of this run),
    // so the next STATE is answered from a plan that knows it instead of
    // the one after (docs/reference-channel.md, "Reaction latency").
    if (have_sample && sample_generation == reset_generation_.load() && TargetChangedSincePlan()) {
      replans_.fetch_add(1);
      Plan(samples_.Read());
      continue;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
}

bool MpcController::TargetChangedSincePlan() const {
  return stream_ && stream_->last_change() > planned_reference_;
}

PlannerStats MpcController::planner_stats() const {
  PlannerStats st;
  st.plans = plans_.load();
  st.failures = failures_.load();
  st.overruns = overruns_.load();
  st.last_iterations = last_iterations_.load();
  st.last_plan_s = last_plan_s_.load();
  st.target_change_plans = replans_.load();
  return st;
}

}  // namespace pneuma
