#include "pneuma/runners/control/pidf_controller.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pneuma/models/parametric.h"
#include "pneuma/problems/build_problem.h"
#include "pneuma/runners/control/streamed_reference.h"

namespace pneuma {

PidfController::PidfController(const ProblemConfig& config, PidfGains gains)
    : problem_(BuildProblem(config)), config_(config), gains_(gains) {
  n_act_ = static_cast<int>(problem_.pressure_index.size());
  if (n_act_ < 1 || n_act_ > kMaxActuators || problem_.nu() != n_act_ || problem_.nx() != 2 * n_act_)
    throw std::invalid_argument(problem_.name + ": the PIDF baseline controls chamber actuators only");
  Reset();
}

void PidfController::Reset() {
  integral_.fill(0);
  d_filtered_.fill(0);
  started_ = false;
}

double PidfController::DesiredPressure(int a, double t) const {
  if (stream_) {
    const StreamedTarget& target = stream_->ForReplies();  // Reply and the metrics: the reply thread
    if (target.active()) return target.At(a, t);
  }
  return ProblemPressure(a, t);
}

double PidfController::ProblemPressure(int a, double t) const {
  const Problem& p = problem_.separable() ? problem_.blocks[a] : problem_;
  return p.references.empty() ? std::nan("") : p.references[0]->At(t) * 1e6;
}

// s(u) is monotone in u: bisection over the command range.
double PidfController::FeedForward(double p_des, double p_c, double p_r) const {
  double lo = problem_.u_min[0], hi = problem_.u_max[0];
  for (int i = 0; i < 50; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (SteadyPressure(config_.parametric, mid, p_c, p_r) < p_des) lo = mid;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

ReplyOutcome PidfController::Reply(const PlantSample& s, uint64_t, double* u) {
  ReplyOutcome out;
  // One streamed target for every actuator of this reply (a newer one may
  // be published meanwhile): the commands react to exactly this one.
  const StreamedTarget* target = stream_ ? &stream_->ForReplies() : nullptr;
  if (target && !target->active()) target = nullptr;
  if (target) out.reference_stamp = target->stamp;
  const double dt = started_ ? std::max(1e-6, s.t - last_t_) : 0.0;
  const double alpha = dt > 0 ? dt / (dt + 1.0 / (2 * M_PI * gains_.d_cutoff_hz)) : 0.0;
  for (int a = 0; a < n_act_; ++a) {
    if ((s.bad_mask >> a) & 1u) {
      u[a] = gains_.u_safe;
      out.flags |= kReplySafe;
      continue;
    }
    const double p_des_pa = target ? target->At(a, s.t) : ProblemPressure(a, s.t);
    const double p = s.p[a] * 1e-6, p_des = p_des_pa * 1e-6;  // MPa
    const double e = p_des - p;
    if (started_) d_filtered_[a] += alpha * (-(p - last_p_[a]) / dt - d_filtered_[a]);
    last_p_[a] = p;
    const double ff = gains_.kff * FeedForward(p_des, s.p_c * 1e-6, s.p_r * 1e-6);
    const double unclamped = ff + gains_.kp * e + gains_.ki * integral_[a] + gains_.kd * d_filtered_[a];
    const double lo = problem_.u_min[a], hi = problem_.u_max[a];
    u[a] = std::clamp(unclamped, lo, hi);
    // Integrate only while the command is not saturated in the error's direction.
    if (!((unclamped > hi && e > 0) || (unclamped < lo && e < 0))) integral_[a] += e * dt;
  }
  last_t_ = s.t;
  started_ = true;
  return out;
}

}  // namespace pneuma
