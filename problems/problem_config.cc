#include "pneuma/problems/problem_config.h"

#include <fmt/format.h>

#include <cmath>

#include "pneuma/models/rk4.h"

namespace pneuma {
namespace {

bool Finite(double v) { return std::isfinite(v); }

std::string Expect(const char* key, const char* what, double got) {
  return fmt::format("{}: expected {}, got {}", key, what, got);
}

std::string ExplainReference(const ReferenceConfig& r, bool joint) {
  // Keys as the problem file spells them: pressures in kPa, the joint's angle in rad.
  const std::string u = joint ? "_rad" : "_kPa";
  const std::string offset = "reference.offset" + u, amplitude = "reference.amplitude" + u;
  switch (r.kind) {
    case ReferenceKind::kSine:
      if (!Finite(r.offset)) return Expect(offset.c_str(), "a finite number", r.offset);
      if (!Finite(r.amplitude)) return Expect(amplitude.c_str(), "a finite number", r.amplitude);
      if (!(Finite(r.freq_hz) && r.freq_hz >= 0)) return Expect("reference.freq_hz", ">= 0 Hz", r.freq_hz);
      if (!Finite(r.phase_rad)) return Expect("reference.phase_rad", "a finite number", r.phase_rad);
      return {};
    case ReferenceKind::kSteps:
    case ReferenceKind::kRandom:
    case ReferenceKind::kJump:
      if (!Finite(r.low) || !Finite(r.high) || !(r.low < r.high))
        return fmt::format("reference.low{0}/high{0}: expected finite low < high, got {1} and {2}", u, r.low, r.high);
      if (r.kind != ReferenceKind::kJump && !(Finite(r.hold_s) && r.hold_s > 0))
        return Expect("reference.hold_s", "> 0 s", r.hold_s);
      if (r.kind == ReferenceKind::kRandom && !(Finite(r.cutoff_hz) && r.cutoff_hz > 0))
        return Expect("reference.cutoff_hz", "> 0 Hz", r.cutoff_hz);
      if (r.kind == ReferenceKind::kJump) {
        if (!(Finite(r.mean_interval_s) && r.mean_interval_s > 0))
          return Expect("reference.mean_interval_s", "> 0 s", r.mean_interval_s);
        if (!(Finite(r.amplitude) && r.amplitude >= 0 && 2 * r.amplitude < r.high - r.low))
          return Expect(amplitude.c_str(), ">= 0 and below half of high - low", r.amplitude);
        if (!(Finite(r.freq_hz) && r.freq_hz >= 0)) return Expect("reference.freq_hz", ">= 0 Hz", r.freq_hz);
      }
      return {};
    case ReferenceKind::kLevels:
      if (r.times_s.empty() || r.times_s.size() != r.levels.size())
        return fmt::format("reference.times_s/levels{}: expected two lists of equal, non-zero length, got {} and {}", u,
                           r.times_s.size(), r.levels.size());
      if (r.times_s[0] != 0.0) return Expect("reference.times_s[0]", "0", r.times_s[0]);
      for (size_t i = 0; i < r.times_s.size(); ++i) {
        if (!Finite(r.times_s[i]) || !Finite(r.levels[i])) return "reference.times_s/levels: expected finite numbers";
        if (i > 0 && !(r.times_s[i] > r.times_s[i - 1]))
          return fmt::format("reference.times_s: expected strictly ascending times, got {} after {}", r.times_s[i],
                             r.times_s[i - 1]);
      }
      return {};
  }
  return "reference.kind: unknown";
}

}  // namespace

double ProblemConfig::SmallestVolumeCm3() const {
  return volume.moving ? volume.base_cm3 + volume.area_m2 * (volume.l_mid_mm - std::abs(volume.l_amp_mm)) * 1e3
                       : volume.volume_cm3;
}

int ProblemConfig::ThinPlateSubsteps() const {
  if (integrator.substeps != kSubstepsAuto) return integrator.substeps;
  const double h_max = ThinPlateRk4StableSubstep(thinplate, SmallestVolumeCm3() * 1e-6);
  return static_cast<int>(std::clamp(std::ceil(dt / h_max), 1.0, kMaxRk4Substeps + 1.0));
}

std::string ProblemConfig::ExplainRk4Stability() const {
  if (model != ModelKind::kThinPlate || integrator.kind != Integrator::kRk4) return {};
  const double v_min_cm3 = SmallestVolumeCm3();
  if (!(v_min_cm3 > 0) || !thinplate.Explain().empty()) return {};  // reported by Explain itself
  if (integrator.substeps == kSubstepsAuto) {
    const int n = ThinPlateSubsteps();
    if (n <= kMaxRk4Substeps) return {};
    return fmt::format(
        "model.substeps: auto needs {} RK4 substeps per horizon.dt {} s (more than {}); use a shorter horizon.dt or "
        "model.integrator: cvodes",
        n, dt, kMaxRk4Substeps);
  }
  const double h = dt / integrator.substeps, h_max = ThinPlateRk4StableSubstep(thinplate, v_min_cm3 * 1e-6);
  if (h <= h_max) return {};
  return fmt::format(
      "horizon.dt / model.substeps: the RK4 substep {:.4g} s (horizon.dt {} s / model.substeps {}) exceeds the "
      "stability limit {:.4g} s of the thin-plate chamber (its shortest time constant is {:.4g} s: every port open "
      "into {:.4g} cm^3); use model.substeps >= {}, a shorter horizon.dt, or model.integrator: cvodes",
      h, dt, integrator.substeps, h_max, h_max / kRk4RealStabilityLimit, v_min_cm3,
      static_cast<long long>(std::ceil(dt / h_max)));
}

std::string ProblemConfig::Explain() const {
  if (N < 1) return fmt::format("horizon.N: expected an integer >= 1, got {}", N);
  if (!(Finite(dt) && dt > 0)) return Expect("horizon.dt", "> 0 s", dt);
  if (!Finite(t0)) return Expect("horizon.t0", "a finite time", t0);
  if (!(Finite(pr_kPa) && pr_kPa > 0)) return Expect("supply.pr_kPa", "> 0 kPa", pr_kPa);
  if (!(Finite(pc_kPa) && pc_kPa > pr_kPa))
    return fmt::format("supply.pc_kPa: expected > supply.pr_kPa ({} kPa), got {}", pr_kPa, pc_kPa);
  if (!Finite(u_min) || !Finite(u_max) || !(u_min < u_max))
    return fmt::format("bounds.u_min/u_max: expected finite u_min < u_max, got {} and {}", u_min, u_max);
  if (!(Finite(x0_p_kPa) && x0_p_kPa > 0)) return Expect("x0.p_kPa", "> 0 kPa", x0_p_kPa);
  if (!Finite(x0_w)) return Expect("x0.w", "a finite command in V", x0_w);
  if (!Finite(x0_th) || !Finite(x0_th_dot)) return "x0.th/th_dot: expected finite numbers";
  if (!volume.moving && !(Finite(volume.volume_cm3) && volume.volume_cm3 > 0))
    return Expect("model.volume_cm3", "> 0 cm^3", volume.volume_cm3);
  if (volume.moving) {
    if (!(Finite(volume.base_cm3) && volume.base_cm3 > 0)) return Expect("model.motion.base_cm3", "> 0", volume.base_cm3);
    if (!(Finite(volume.area_m2) && volume.area_m2 > 0)) return Expect("model.motion.area_m2", "> 0", volume.area_m2);
    if (!(Finite(volume.l_mid_mm) && Finite(volume.l_amp_mm) && volume.l_mid_mm - std::abs(volume.l_amp_mm) >= 0))
      return "model.motion.l_mid_mm/l_amp_mm: expected finite values with l_mid >= |l_amp| (length stays >= 0)";
    if (!(Finite(volume.freq_hz) && volume.freq_hz >= 0)) return Expect("model.motion.freq_hz", ">= 0 Hz", volume.freq_hz);
  }
  if (hand && model == ModelKind::kJoint)
    return "model.kind: hand problems need parametric or thinplate actuators, got joint";
  if (volume.moving && (hand || model == ModelKind::kJoint))
    return "model.motion: only single-chamber problems take a prescribed motion (the joint and the hand compute "
           "their own volumes)";
  switch (model) {
    case ModelKind::kParametric:
      if (auto why = parametric.Explain(u_min, u_max); !why.empty()) return "model." + why;
      break;
    case ModelKind::kThinPlate:
      if (auto why = thinplate.Explain(); !why.empty()) return "model.thinplate." + why;
      if (integrator.kind == Integrator::kRk4 && integrator.substeps < 1 && integrator.substeps != kSubstepsAuto)
        return fmt::format("model.substeps: expected an integer >= 1 or auto, got {}", integrator.substeps);
      if (!(integrator.rtol > 0 && integrator.atol > 0)) return "model.rtol/atol: expected > 0";
      if (!hand)
        if (auto why = ExplainRk4Stability(); !why.empty()) return why;
      break;
    case ModelKind::kJoint:
      if (auto why = parametric.Explain(u_min, u_max); !why.empty()) return "model." + why;
      if (auto why = joint.Explain(); !why.empty()) return "model." + why;
      if (joint_substeps < 1) return fmt::format("model.substeps: expected an integer >= 1, got {}", joint_substeps);
      break;
  }
  if (auto why = ExplainReference(reference, model == ModelKind::kJoint); !why.empty()) return why;
  const double weights[] = {cost.alpha_p, cost.alpha_u, cost.alpha_w, cost.alpha_th, cost.alpha_cc};
  const char* names[] = {"cost.alpha_p", "cost.alpha_u", "cost.alpha_w", "cost.alpha_th", "cost.alpha_cc"};
  for (int i = 0; i < 5; ++i)
    if (!(Finite(weights[i]) && weights[i] >= 0)) return Expect(names[i], ">= 0", weights[i]);
  if (!(Finite(cost.eps_p) && cost.eps_p > 0)) return Expect("cost.eps_p", "> 0 MPa", cost.eps_p);
  if (!(Finite(cost.eps_u) && cost.eps_u > 0)) return Expect("cost.eps_u", "> 0 V", cost.eps_u);
  if (!Finite(cost.udes)) return Expect("cost.udes", "a finite command in V", cost.udes);
  if (constraints.has_p_max && !(Finite(constraints.p_max_kPa) && constraints.p_max_kPa > 0))
    return Expect("constraints.p_max_kPa", "> 0 kPa", constraints.p_max_kPa);
  if (constraints.has_du_max && !(Finite(constraints.du_max) && constraints.du_max > 0))
    return Expect("constraints.du_max", "> 0 V", constraints.du_max);
  if (hand && !(hand_config.n_act >= 1 && hand_config.n_act <= 64))
    return fmt::format("hand.n_act: expected 1..64, got {}", hand_config.n_act);
  return {};
}

}  // namespace pneuma
