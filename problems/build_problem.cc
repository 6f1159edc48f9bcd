#include "pneuma/problems/build_problem.h"

#include <fmt/format.h>

#include <stdexcept>

#include "pneuma/problems/path_constraints.h"

namespace pneuma {
namespace {

constexpr double kMPaPerKPa = 1e-3;

std::shared_ptr<const Reference> MakeReference(const ReferenceConfig& r, double scale) {
  switch (r.kind) {
    case ReferenceKind::kSine:
      return MakeSine(r.offset * scale, r.amplitude * scale, r.freq_hz, r.phase_rad);
    case ReferenceKind::kSteps:
      return MakeSteps(r.low * scale, r.high * scale, r.hold_s, r.seed);
    case ReferenceKind::kRandom:
      return MakeRandom(r.low * scale, r.high * scale, r.hold_s, r.cutoff_hz, r.seed);
    case ReferenceKind::kLevels: {
      std::vector<double> lv = r.levels;
      for (double& v : lv) v *= scale;
      return MakeLevels(r.times_s, lv);
    }
    case ReferenceKind::kJump:
      return MakeJump(r.low * scale, r.high * scale, r.amplitude * scale, r.freq_hz, r.mean_interval_s, r.seed);
  }
  throw std::invalid_argument("reference.kind: unknown");
}

std::shared_ptr<const ExogenousProfile> MakeInputs(const ProblemConfig& c, int n_act) {
  const double pc = c.pc_kPa * 1e3, pr = c.pr_kPa * 1e3;
  if (c.volume.moving) {
    return MakeMovingChamber(c.volume.base_cm3 * 1e-6, c.volume.area_m2, c.volume.l_mid_mm * 1e-3,
                             c.volume.l_amp_mm * 1e-3, c.volume.freq_hz, pc, pr);
  }
  return MakeConstantInputs(std::vector<ActuatorInputs>(n_act, ActuatorInputs{c.volume.volume_cm3 * 1e-6, 0.0, pc, pr}));
}

void AddConstraints(const ProblemConfig& c, std::vector<int> p_idx, std::vector<int> u_idx, std::vector<int> w_idx,
                    Problem& p) {
  if (c.constraints.has_p_max) p.constraints.push_back(MakePressureCeiling(std::move(p_idx), c.constraints.p_max_kPa * kMPaPerKPa));
  if (c.constraints.has_du_max) p.constraints.push_back(MakeRateLimit(std::move(u_idx), std::move(w_idx), c.constraints.du_max));
}

Problem BuildChamber(const ProblemConfig& c) {
  Problem p;
  p.name = c.name;
  p.description = c.description;
  p.N = c.N;
  p.dt = c.dt;
  p.t0 = c.t0;
  if (c.model == ModelKind::kParametric) {
    p.dynamics = MakeParametricChamberDynamics(c.parametric);
  } else {
    IntegratorSettings integrator = c.integrator;
    if (integrator.kind == Integrator::kRk4) integrator.substeps = c.ThinPlateSubsteps();
    p.dynamics = MakeThinPlateChamberDynamics(c.thinplate, integrator);
  }
  p.cost = MakeChamberTrackingCost(c.cost);
  p.references = {MakeReference(c.reference, kMPaPerKPa)};
  p.exogenous = MakeInputs(c, 1);
  p.x0 = Eigen::Vector2d(c.x0_p_kPa * kMPaPerKPa, c.x0_w);
  p.u_min = Eigen::VectorXd::Constant(1, c.u_min);
  p.u_max = Eigen::VectorXd::Constant(1, c.u_max);
  AddConstraints(c, {0}, {0}, {1}, p);
  p.pressure_index = {0};
  p.pressure_ref_index = {0};
  p.Resample();
  return p;
}

Problem BuildJoint(const ProblemConfig& c) {
  Problem p;
  p.name = c.name;
  p.description = c.description;
  p.N = c.N;
  p.dt = c.dt;
  p.t0 = c.t0;
  p.dynamics = MakeJointDynamics(c.joint, c.parametric, c.joint_substeps);
  p.cost = MakeJointTrackingCost(c.cost);
  p.references = {MakeReference(c.reference, 1.0)};  // radians
  p.exogenous = MakeInputs(c, 2);
  p.x0.resize(6);
  p.x0 << c.x0_th, c.x0_th_dot, c.x0_p_kPa * kMPaPerKPa, c.x0_p_kPa * kMPaPerKPa, c.x0_w, c.x0_w;
  p.u_min = Eigen::VectorXd::Constant(2, c.u_min);
  p.u_max = Eigen::VectorXd::Constant(2, c.u_max);
  AddConstraints(c, {2, 3}, {0, 1}, {4, 5}, p);
  p.pressure_index = {2, 3};
  p.pressure_ref_index = {-1, -1};  // the joint tracks an angle
  p.angle_index = {0};
  p.angle_ref_index = {0};
  p.Resample();
  return p;
}

// Each hand actuator: its own seeded reference (sines on even, random on odd
// channels) and its own measured volume, held over the horizon.
Problem BuildHand(const ProblemConfig& c) {
  std::vector<Problem> blocks;
  const uint64_t seed = c.hand_config.seed;
  for (int a = 0; a < c.hand_config.n_act; ++a) {
    ProblemConfig b = c;
    b.hand = false;
    b.name = fmt::format("{}/a{:02d}", c.name, a);
    const double u1 = SeededUniform(seed, 4 * a), u2 = SeededUniform(seed, 4 * a + 1),
                 u3 = SeededUniform(seed, 4 * a + 2), u4 = SeededUniform(seed, 4 * a + 3);
    if (a % 2 == 0) {
      b.reference.kind = ReferenceKind::kSine;
      b.reference.offset = 300 + 100 * u1;
      b.reference.amplitude = 50 + 100 * u2;
      b.reference.freq_hz = 0.5 + 1.5 * u3;
      b.reference.phase_rad = 6.283185307179586 * u4;
    } else {
      b.reference.kind = ReferenceKind::kRandom;
      b.reference.low = 150;
      b.reference.high = 550;
      b.reference.hold_s = 0.25;
      b.reference.cutoff_hz = 3.0;
      b.reference.seed = seed * 1000 + a;
    }
    b.volume.moving = false;
    b.volume.volume_cm3 = 3.0 + 6.8e-5 * (37.5e-3 * u1) * 1e6;  // tube + bore * a length in the stroke
    if (auto why = b.ExplainRk4Stability(); !why.empty()) throw std::invalid_argument(b.name + ": " + why);
    blocks.push_back(BuildChamber(b));
  }
  Problem p = StackBlocks(c.name, std::move(blocks));
  p.description = c.description;
  return p;
}

}  // namespace

Problem BuildProblem(const ProblemConfig& config) {
  if (auto why = config.Explain(); !why.empty()) throw std::invalid_argument(why);
  Problem p;
  if (config.hand) {
    p = BuildHand(config);
  } else if (config.model == ModelKind::kJoint) {
    p = BuildJoint(config);
  } else {
    p = BuildChamber(config);
  }
  if (auto why = p.Explain(); !why.empty()) throw std::invalid_argument(config.name + ": " + why);
  return p;
}

}  // namespace pneuma
