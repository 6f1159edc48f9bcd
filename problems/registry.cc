#include "pneuma/problems/registry.h"

#include <fmt/format.h>

#include <functional>
#include <stdexcept>

namespace pneuma {
namespace {

ProblemConfig ChamberSine() {
  ProblemConfig c;
  c.model = ModelKind::kParametric;
  c.volume.volume_cm3 = 5.0;
  c.reference.kind = ReferenceKind::kSine;
  c.reference.offset = 350;
  c.reference.amplitude = 150;
  c.reference.freq_hz = 2.0;
  c.x0_p_kPa = c.pr_kPa;
  return c;
}

ProblemConfig ChamberSteps() {
  ProblemConfig c = ChamberSine();
  c.reference.kind = ReferenceKind::kSteps;
  c.reference.low = 150;
  c.reference.high = 550;
  c.reference.hold_s = 0.25;
  c.reference.seed = 1;
  return c;
}

ProblemConfig ChamberRandom() {
  ProblemConfig c = ChamberSteps();
  c.reference.kind = ReferenceKind::kRandom;
  c.reference.cutoff_hz = 3.0;
  return c;
}

ProblemConfig ChamberThinPlate() {
  ProblemConfig c = ChamberSine();
  c.model = ModelKind::kThinPlate;
  c.integrator.kind = Integrator::kRk4;
  c.integrator.substeps = kSubstepsAuto;
  return c;
}

ProblemConfig MuscleMoving() {
  ProblemConfig c = ChamberThinPlate();
  c.thinplate.a_seal = 1e-8;
  c.volume.moving = true;
  c.volume.base_cm3 = 3.0;
  c.volume.area_m2 = 6.8e-5;
  c.volume.l_mid_mm = 18.75;
  c.volume.l_amp_mm = 15.0;
  c.volume.freq_hz = 0.5;
  c.reference.freq_hz = 1.0;
  return c;
}

ProblemConfig Joint1Dof() {
  ProblemConfig c = ChamberSine();
  c.model = ModelKind::kJoint;
  c.joint_substeps = 4;
  c.reference.kind = ReferenceKind::kSine;
  c.reference.offset = 0.0;
  c.reference.amplitude = 0.3;  // rad
  c.reference.freq_hz = 1.0;
  c.reference.low = -0.3;       // rad, for steps/random/jump references
  c.reference.high = 0.3;
  return c;
}

ProblemConfig Hand40() {
  ProblemConfig c = ChamberSine();
  c.hand = true;
  c.hand_config.n_act = 40;
  c.hand_config.seed = 40;
  return c;
}

struct Entry {
  ShippedProblem info;
  std::function<ProblemConfig()> make;
};

const std::vector<Entry>& Table() {
  static const std::vector<Entry> table = {
      {{"chamber-sine", "parametric 5 cm^3 chamber, sine 350 +- 150 kPa at 2 Hz, x0 = [p_r, 0]"}, ChamberSine},
      {{"chamber-steps", "parametric chamber, seeded steps in [150, 550] kPa held 0.25 s"}, ChamberSteps},
      {{"chamber-random", "parametric chamber, seeded steps low-passed at 3 Hz"}, ChamberRandom},
      {{"chamber-thinplate", "thin-plate chamber (stiff, RK4 substeps or CVODES), sine as chamber-sine"},
       ChamberThinPlate},
      {{"muscle-moving", "thin-plate muscle with seal leak and moving piston, sine at 1 Hz"}, MuscleMoving},
      {{"joint-1dof", "antagonistic joint, 6 coupled states, 2 commands, th sine 0.3 rad at 1 Hz"}, Joint1Dof},
      {{"hand-40", "40 independent parametric actuators with seeded sine/random references (separable)"}, Hand40},
  };
  return table;
}

}  // namespace

const std::vector<ShippedProblem>& ShippedProblems() {
  static const std::vector<ShippedProblem> list = [] {
    std::vector<ShippedProblem> l;
    for (const auto& e : Table()) l.push_back(e.info);
    return l;
  }();
  return list;
}

bool IsShippedProblem(const std::string& name) {
  for (const auto& e : Table())
    if (e.info.name == name) return true;
  return false;
}

ProblemConfig ShippedProblemConfig(const std::string& name) {
  std::string names;
  for (const auto& e : Table()) {
    if (e.info.name == name) {
      ProblemConfig c = e.make();
      c.name = e.info.name;
      c.description = e.info.description;
      return c;
    }
    names += (names.empty() ? "" : ", ") + e.info.name;
  }
  throw std::invalid_argument(fmt::format("unknown problem '{}'; shipped problems: {}", name, names));
}

}  // namespace pneuma
