#include "pneuma/problems/exogenous.h"

#include <cmath>
#include <stdexcept>

namespace pneuma {
namespace {

class ConstantInputs final : public ExogenousProfile {
 public:
  explicit ConstantInputs(std::vector<ActuatorInputs> in) : in_(std::move(in)) {}
  int n_act() const override { return static_cast<int>(in_.size()); }
  void At(double, ActuatorInputs* out) const override {
    for (size_t i = 0; i < in_.size(); ++i) out[i] = in_[i];
  }

 private:
  std::vector<ActuatorInputs> in_;
};

class MovingChamber final : public ExogenousProfile {
 public:
  MovingChamber(double v_base, double area, double l_mid, double l_amp, double f, double pc, double pr)
      : v_base_(v_base), area_(area), l_mid_(l_mid), l_amp_(l_amp), w_(2 * M_PI * f), pc_(pc), pr_(pr) {}
  int n_act() const override { return 1; }
  void At(double t, ActuatorInputs* out) const override {
    const double l = l_mid_ + l_amp_ * std::sin(w_ * t);
    const double l_dot = l_amp_ * w_ * std::cos(w_ * t);
    out[0] = ActuatorInputs{v_base_ + area_ * l, area_ * l_dot, pc_, pr_};
  }

 private:
  double v_base_, area_, l_mid_, l_amp_, w_, pc_, pr_;
};

}  // namespace

std::shared_ptr<const ExogenousProfile> MakeConstantInputs(std::vector<ActuatorInputs> inputs) {
  if (inputs.empty()) throw std::invalid_argument("exogenous inputs: need at least one actuator");
  return std::make_shared<ConstantInputs>(std::move(inputs));
}

std::shared_ptr<const ExogenousProfile> MakeMovingChamber(double v_base, double area, double l_mid, double l_amp,
                                                          double freq_hz, double p_c, double p_r) {
  return std::make_shared<MovingChamber>(v_base, area, l_mid, l_amp, freq_hz, p_c, p_r);
}

}  // namespace pneuma
