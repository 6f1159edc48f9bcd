#include "pneuma/runners/control/state_map.h"

#include <stdexcept>

#include "fmt/format.h"

namespace pneuma {
namespace {

bool Bad(const PlantSample& s, int a) { return (s.bad_mask >> a) & 1u; }

class ChamberStates final : public StateMap {
 public:
  explicit ChamberStates(int n_act) : StateMap(n_act) {}
  void ToState(const PlantSample& s, const double* w, const double* bias, double* x) const override {
    for (int a = 0; a < n_act_; ++a) {
      if (!Bad(s, a)) x[2 * a] = s.p[a] * 1e-6 - bias[a];
      x[2 * a + 1] = w[a];
    }
  }
};

class JointStates final : public StateMap {
 public:
  explicit JointStates(const JointParams& j) : StateMap(2), per_rad_(2.0 * j.area * j.r_p) {}
  void ToState(const PlantSample& s, const double* w, const double* bias, double* x) const override {
    if (!Bad(s, 0) && !Bad(s, 1)) {
      x[0] = Angle(s, 0);
      x[1] = (s.v_dot[0] - s.v_dot[1]) / per_rad_;
    }
    for (int a = 0; a < 2; ++a) {
      if (!Bad(s, a)) x[2 + a] = s.p[a] * 1e-6 - bias[a];
      x[4 + a] = w[a];
    }
  }
  int n_joints() const override { return 1; }
  double Angle(const PlantSample& s, int) const override { return (s.v[0] - s.v[1]) / per_rad_; }

 private:
  double per_rad_;  // v1 - v2 per radian [m^3/rad]
};

}  // namespace

void StateMap::ToInputs(const PlantSample& s, ActuatorInputs* inputs) const {
  for (int a = 0; a < n_act_; ++a)
    if (!Bad(s, a)) inputs[a] = ActuatorInputs{s.v[a], s.v_dot[a], s.p_c, s.p_r};
}

std::unique_ptr<StateMap> StateMap::For(const ProblemConfig& config, const Problem& p) {
  const int n = static_cast<int>(p.pressure_index.size());
  if (n < 1 || n > kMaxActuators || p.nu() != n || p.n_exo() != n)
    throw std::invalid_argument(fmt::format("{}: MPC over the wire needs one command and one exogenous input per "
                                            "actuator (1..{}); this problem has {} commands, {} inputs",
                                            p.name, kMaxActuators, p.nu(), p.n_exo()));
  if (!config.hand && config.model == ModelKind::kJoint) {
    // BuildJoint's layout; checked so a change there cannot go unnoticed here.
    if (p.nx() != 6 || n != 2 || p.pressure_index[0] != 2 || p.pressure_index[1] != 3)
      throw std::invalid_argument(p.name + ": the joint's state layout is not [th, th_dot, p1, p2, w1, w2]");
    return std::make_unique<JointStates>(config.joint);
  }
  bool chambers = p.nx() == 2 * n;
  for (int a = 0; chambers && a < n; ++a) chambers = p.pressure_index[a] == 2 * a;
  if (!chambers)
    throw std::invalid_argument(p.name + ": MPC over the wire needs chamber actuators with state [p, w] each, "
                                "or the joint (joint-1dof)");
  return std::make_unique<ChamberStates>(n);
}

}  // namespace pneuma
