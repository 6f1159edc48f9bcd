#include "pneuma/runners/control/rig_plant.h"

#include "pneuma/hardware/protocol/sensor_validity.h"

namespace pneuma {

namespace {

class RigPlant final : public Plant {
 public:
  explicit RigPlant(const RigConfig& c) : driver_(c) {}
  std::string label() const override { return "simulated_rig"; }
  int n_act() const override { return driver_.n_act(); }
  double dt() const override { return 1.0 / driver_.rate_hz(); }
  void Sample(PlantSample& s) override {
    driver_.ReadState(state_);
    s.t = state_.header.t_ns * 1e-9;
    s.n_act = driver_.n_act();
    s.p_c = state_.p_c;
    s.p_r = state_.p_r;
    for (int a = 0; a < s.n_act; ++a) {
      s.p[a] = state_.p[a];
      s.v[a] = state_.v[a];
      s.v_dot[a] = state_.v_dot[a];
    }
    s.bad_mask = BadSensorMask(state_, s.n_act);
  }
  void Apply(const double* u) override { driver_.WriteCommands(u, driver_.n_act()); }

 private:
  InProcessDriver driver_;
  StateMessage state_;
};

}  // namespace

std::unique_ptr<Plant> MakeRigPlant(const RigConfig& config) { return std::make_unique<RigPlant>(config); }

}  // namespace pneuma
