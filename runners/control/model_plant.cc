#include <stdexcept>

#include "pneuma/models/joint.h"
#include "pneuma/problems/build_problem.h"
#include "pneuma/runners/control/plant.h"

namespace pneuma {
namespace {

class ModelPlant final : public Plant {
 public:
  explicit ModelPlant(const ProblemConfig& c) : p_(BuildProblem(c)) {
    n_act_ = static_cast<int>(p_.pressure_index.size());
    joint_ = !c.hand && c.model == ModelKind::kJoint;
    joint_params_ = c.joint;
    if (n_act_ < 1 || n_act_ > kMaxActuators || (p_.nx() != 2 * n_act_ && !joint_))
      throw std::invalid_argument(p_.name + ": the model plant simulates chamber actuators or the joint only");
    // One stage of the problem's map per tick, with the inputs of time t.
    p_.N = 1;
    p_.Resample();
    x_ = p_.x0;
    xn_ = x_;
    data_ = p_.dynamics->CreateData();
  }
  std::string label() const override { return "planning_model"; }
  int n_act() const override { return n_act_; }
  double dt() const override { return p_.dt; }
  void Sample(PlantSample& s) override {
    s.t = t_;
    s.n_act = n_act_;
    const ActuatorInputs* in = p_.View(0).exo;
    s.p_c = in[0].p_c;
    s.p_r = in[0].p_r;
    for (int a = 0; a < n_act_; ++a) {
      s.p[a] = x_[p_.pressure_index[a]] * 1e6;
      s.v[a] = in[a].v;
      s.v_dot[a] = in[a].v_dot;
      // The joint's muscles: the volumes the angle sets (what a rig's sensors report).
      if (joint_) JointChamberVolume(joint_params_, a, x_[0], x_[1], s.v[a], s.v_dot[a]);
    }
    s.bad_mask = 0;
  }
  void Apply(const double* u) override {
    Eigen::Map<const Eigen::VectorXd> uu(u, p_.nu());
    p_.dynamics->Step(p_.View(0), x_, uu, xn_, *data_);
    x_.swap(xn_);
    t_ += p_.dt;
    p_.SetStartTime(t_);
  }

 private:
  Problem p_;
  int n_act_ = 0;
  bool joint_ = false;
  JointParams joint_params_;
  double t_ = 0;
  Eigen::VectorXd x_, xn_;
  std::unique_ptr<DynamicsData> data_;
};

}  // namespace

std::unique_ptr<Plant> MakeModelPlant(const ProblemConfig& config) { return std::make_unique<ModelPlant>(config); }

}  // namespace pneuma
