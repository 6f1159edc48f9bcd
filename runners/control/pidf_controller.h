#pragma once
// The baseline the MPC must beat: per actuator a PID on the pressure error
// with feed-forward u_ff = s^-1(p_des) (the inverse of the parametric
// steady-state map), derivative on the measurement (no kick), and
// conditional-integration anti-windup. It reacts; it cannot anticipate.
#include <array>

#include "pneuma/problems/ocp.h"
#include "pneuma/problems/problem_config.h"
#include "pneuma/runners/control/controller.h"

namespace pneuma {

struct PidfGains {
  // Defaults tuned on chamber-sine/-steps against the planning model (a
  // grid over kp x ki; higher kp tracks the model better but amplifies noise).
  double kp = 10.0;      ///< [V/MPa]
  double ki = 20.0;      ///< [V/(MPa s)]
  double kd = 0.0;       ///< [V s/MPa], on the filtered measurement
  double kff = 1.0;      ///< feed-forward weight [-]
  double d_cutoff_hz = 30.0;  ///< derivative low-pass
  double u_safe = -1.0;
};

class PidfController final : public Controller {
 public:
  PidfController(const ProblemConfig& config, PidfGains gains);
  std::string name() const override { return "pidf"; }
  int n_act() const override { return n_act_; }
  double u_safe() const override { return gains_.u_safe; }
  void Reset() override;
  void Offer(const PlantSample&) override {}
  void PlanNow(const PlantSample&) override {}
  ReplyOutcome Reply(const PlantSample& s, uint64_t now_ns, double* u) override;
  double DesiredPressure(int a, double t) const override;
  std::string StreamRefusal() const override { return ""; }
  void UseStream(ReferenceStream* stream) override { stream_ = stream; }

 private:
  double FeedForward(double p_des, double p_c, double p_r) const;
  // The problem's reference of actuator a at t [Pa] (no stream, or not active yet).
  double ProblemPressure(int a, double t) const;
  Problem problem_;
  ReferenceStream* stream_ = nullptr;  // commander's targets (not owned), or none
  ProblemConfig config_;
  PidfGains gains_;
  int n_act_ = 0;
  double last_t_ = 0;
  bool started_ = false;
  std::array<double, kMaxActuators> integral_{}, last_p_{}, d_filtered_{};
};

}  // namespace pneuma
