#include "pneuma/runners/control/closed_loop.h"

#include "pneuma/runners/control/rig_plant.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <stdexcept>

#include "pneuma/common/quantile.h"
#include "pneuma/common/tracking_error.h"

namespace pneuma {

LatencyModel LatencyModel::Parse(const std::string& text) {
  LatencyModel m;
  if (text == "measured") return m;
  if (text == "0") {
    m.kind = kZero;
    return m;
  }
  try {
    size_t used = 0;
    m.fixed_ms = std::stod(text, &used);
    if (used == text.size() && m.fixed_ms >= 0 && std::isfinite(m.fixed_ms)) {
      m.kind = kFixed;
      return m;
    }
  } catch (const std::exception&) {
  }
  throw std::invalid_argument(fmt::format("--latency: expected measured, 0 or a delay in ms, got '{}'", text));
}

ClosedLoopMetrics RunClosedLoop(Controller& c, Plant& plant, const ClosedLoopOptions& o, ClosedLoopTrace* trace) {
  const int n = plant.n_act();
  if (n != c.n_act())
    throw std::invalid_argument(fmt::format("controller has {} actuators, plant {}", c.n_act(), plant.n_act()));
  const double dt = plant.dt();
  const int ticks = static_cast<int>(std::lround(o.duration_s / dt));
  ClosedLoopMetrics m;
  m.plant = plant.label();
  std::vector<double> compute_ms;
  std::deque<PlantSample> history;  // samples not yet planned from (latency > 0)
  std::vector<double> u(n, c.u_safe()), u_prev(n, c.u_safe()), u_lo(n, 1e9), u_hi(n, -1e9);
  TrackingError pressure, angle;  // over all actuators / joints, after settle_s
  int delay_ticks = 0;
  c.Reset();
  if (trace) {
    trace->t.clear();
    trace->p_kPa.assign(n, {});
    trace->pdes_kPa.assign(n, {});
    trace->u.assign(n, {});
    trace->theta_rad.assign(c.n_joints(), {});
    trace->theta_des_rad.assign(c.n_joints(), {});
    trace->compute_ms.clear();
  }
  for (int k = 0; k < ticks; ++k) {
    PlantSample s;
    plant.Sample(s);
    s.seq = static_cast<uint32_t>(k);
    s.received_ns = static_cast<uint64_t>(std::llround(s.t * 1e9));
    history.push_back(s);
    // Plan from the sample whose policy becomes usable now.
    const int d = o.latency.kind == LatencyModel::kZero ? 0
                  : o.latency.kind == LatencyModel::kFixed
                      ? static_cast<int>(std::ceil(o.latency.fixed_ms * 1e-3 / dt - 1e-9))
                      : delay_ticks;
    if (static_cast<int>(history.size()) > d) {
      const PlantSample& from = history[history.size() - 1 - d];
      const auto t0 = std::chrono::steady_clock::now();
      c.PlanNow(from);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      compute_ms.push_back(ms);
      if (ms > dt * 1e3) ++m.deadline_misses;
      // Measured latency: an asynchronous planner's policy is usable from the
      // next tick at the earliest, later when the plan took longer than a tick.
      delay_ticks = std::max(1, static_cast<int>(std::ceil(ms * 1e-3 / dt)));
      while (static_cast<int>(history.size()) > d + 1) history.pop_front();
    }
    const ReplyOutcome r = c.Reply(s, s.received_ns, u.data());
    // As the UDP loop offers it to an asynchronous planner: answered. A
    // delayed plan from it is for the tick after it.
    history.back().answered = true;
    for (int a = 0; a < n; ++a) history.back().u_answered[a] = u[a];
    if (r.flags & kReplySafe) ++m.safe_replies;
    for (int a = 0; a < n; ++a) {
      const double pdes = c.DesiredPressure(a, s.t);
      if (s.t >= o.settle_s) pressure.Add((pdes - s.p[a]) * 1e-3);
      if (k > 0) m.command_total_variation += std::abs(u[a] - u_prev[a]) / n;
      u_lo[a] = std::min(u_lo[a], u[a]);
      u_hi[a] = std::max(u_hi[a], u[a]);
      if (trace) {
        trace->p_kPa[a].push_back(s.p[a] * 1e-3);
        trace->pdes_kPa[a].push_back(pdes * 1e-3);
        trace->u[a].push_back(u[a]);
      }
    }
    for (int j = 0; j < c.n_joints(); ++j) {
      double th = 0, th_des = 0;
      c.Angle(j, s, th, th_des);
      if (s.t >= o.settle_s) angle.Add(th_des - th);
      if (trace) {
        trace->theta_rad[j].push_back(th);
        trace->theta_des_rad[j].push_back(th_des);
      }
    }
    if (trace) trace->t.push_back(s.t);
    u_prev = u;
    plant.Apply(u.data());
  }
  m.rmse_kPa = pressure.Rmse();
  m.max_error_kPa = pressure.max_abs;
  m.angle_rmse_rad = angle.Rmse();
  m.angle_max_error_rad = angle.max_abs;
  // Fraction of the valve's hardware range [-5, 5] V the commands spanned.
  for (int a = 0; a < n; ++a) m.valve_range_fraction += std::max(0.0, u_hi[a] - u_lo[a]) / 10.0 / n;
  m.compute_ms_p50 = Quantile(compute_ms, 0.5);
  m.compute_ms_p99 = Quantile(compute_ms, 0.99);
  m.compute_ms_max = compute_ms.empty() ? 0 : *std::max_element(compute_ms.begin(), compute_ms.end());
  if (trace) trace->compute_ms = std::move(compute_ms);
  return m;
}

double MeanAnticipationMs(const ClosedLoopTrace& tr, int a, double jump_kPa, double move_v) {
  const auto& pd = tr.pdes_kPa[a];
  const auto& u = tr.u[a];
  const size_t n = tr.t.size();
  if (n < 3) return 0;
  const double dt = tr.t[1] - tr.t[0];
  const int window = static_cast<int>(std::lround(0.3 / dt));
  double total = 0;
  int steps = 0;
  for (size_t k = 1; k < n; ++k) {
    if (std::abs(pd[k] - pd[k - 1]) < jump_kPa || static_cast<int>(k) < window + 1) continue;
    const double base = u[k - window - 1];
    int first = -1;
    for (size_t j = k - window; j < std::min(n, k + window); ++j)
      if (std::abs(u[j] - base) > move_v) {
        first = static_cast<int>(j);
        break;
      }
    if (first < 0) continue;
    total += (static_cast<double>(k) - first) * dt * 1e3;
    ++steps;
  }
  return steps ? total / steps : 0;
}

std::unique_ptr<Plant> MakeClosedLoopPlant(const std::string& plant, const ProblemConfig& config,
                                           const Controller& c) {
  if (plant == "model") return MakeModelPlant(config);
  RigConfig rc;
  rc.n_act = c.n_act();
  rc.mode = c.n_joints() > 0 ? RigMode::kHand : RigMode::kChamber;
  rc.rate_hz = 1.0 / config.dt;
  return MakeRigPlant(rc);
}

}  // namespace pneuma
