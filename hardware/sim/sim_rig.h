#pragma once
// The simulated rig: the plant the hardware driver stands in for. Pure (no
// I/O, no clock), deterministic for a seed, allocation-free per tick.
//
// State, per actuator i: chamber pressure p_i (thin-plate model, docs/physics.md
// section 4, with the spool position as the valve command and the air-seal
// leak to the room), spool position s_i and velocity (2nd-order lag toward
// the delayed command plus spool noise), and the pressure sensor's low-pass
// output; per joint j (hand mode, actuators 2j and 2j+1): angle th_j and rate
// (section 8, end stops beyond th_max); and the compressor reservoir pressure.
// The coupled stiff system is integrated by CVODES (BDF) with the KLU sparse
// solver on its exact sparse Jacobian (or by fixed-step RK4, as a cross-check),
// reinitialized at every discontinuity of the piecewise-constant inputs (tick
// boundaries and command arrivals after the tube delay). KLU keeps its
// symbolic analysis across reinits (the pattern never changes).
//
// Noise and sensors (each source its own seeded stream, drawn the same
// number of times per tick whatever its size, so switching one off leaves
// the others' sequences unchanged):
// - spool: the spool tracks u_delayed + sigma_u exp(-(u_delayed/u_w)^2) xi,
//   xi ~ N(0, 1) drawn once per tick per valve (held over the tick);
// - pressure: the reading is the sensor's first-order low-pass (a state of
//   the ODE) plus white noise of pressure_noise_std per tick; p_c likewise;
// - length: quantized to length_resolution; v = v_dead + tube + A l_q and
//   v_dot is l_q differenced since the previous reading (hand mode; chamber
//   mode reports the fixed volume and v_dot = 0);
// - disturbance torque per joint: a first-order (AR(1)) filtered noise with
//   std disturbance_std and correlation time disturbance_tau, held per tick;
// - stale readings: with stale_probability a reading keeps its last value.
#include <array>
#include <cstdint>
#include <memory>

#include "pneuma/hardware/sim/rig_config.h"
#include "pneuma/hardware/protocol/wire_protocol.h"

namespace pneuma {

/// What the rig's sensors report at one sample (the STATE payload's fields).
struct RigSensors {
  std::int64_t t_ns = 0;  ///< simulated clock at the sample [ns] (0 at construction)
  int n_act = 0;
  double p_c = 0.0;       ///< supply pressure reading [Pa]
  double p_r = 0.0;       ///< room pressure [Pa]
  std::array<double, kMaxActuators> p{};      ///< chamber pressure reading [Pa] (low-passed, noisy)
  std::array<double, kMaxActuators> v{};      ///< chamber volume from the length sensor [m^3]
  std::array<double, kMaxActuators> v_dot{};  ///< its rate over the last tick [m^3/s]
  std::array<bool, kMaxActuators> valid{};    ///< reading usable (false after an integration failure)
  bool stale = false;     ///< some reading did not refresh this tick (STATE flag bit 1)
};

class SimRig {
 public:
  /// Throws std::invalid_argument when config.Explain() is not empty, and
  /// std::runtime_error when SUNDIALS cannot be set up.
  explicit SimRig(const RigConfig& config);
  ~SimRig();
  SimRig(const SimRig&) = delete;
  SimRig& operator=(const SimRig&) = delete;

  const RigConfig& config() const;
  RigMode mode() const;             ///< config().EffectiveMode()
  int n_act() const;
  int n_joints() const;
  double dt() const;                ///< tick [s], exactly tick_ns() * 1e-9
  std::int64_t tick_ns() const;     ///< round(1e9 / rate_hz) [ns]
  std::int64_t ticks() const;       ///< Advance calls so far
  std::int64_t now_ns() const;      ///< simulated clock [ns] = ticks() * tick_ns()

  /// Advances one tick. u_commands: n_act valve commands [V], clamped to
  /// [u_min, u_max] (a non-finite entry is taken as -1 V, vent). Each command
  /// reaches its spool command_offset_s after the tick start plus the tube
  /// delay; until then the previous command still acts. Use 0 for lockstep
  /// (the command applies at the tick start); values are clamped to [0, dt).
  /// Returns the sensor readings at the end of the tick. Never allocates.
  const RigSensors& Advance(const double* u_commands, double command_offset_s = 0.0);

  /// The newest readings (at construction: the initial state).
  const RigSensors& sensors() const;

  /// False once an integration failed; the plant then holds its last good
  /// state and every reading is marked invalid for that tick.
  bool healthy() const;
  std::uint64_t integration_failures() const;
  /// CVODES internal steps (or RK4 steps) taken by the last Advance.
  long last_internal_steps() const;

  // ---- truth, for tests and logs ----
  double true_pressure(int i) const;     ///< [Pa]
  double filtered_pressure(int i) const; ///< sensor low-pass output before noise [Pa]
  double spool_position(int i) const;    ///< [V]
  double applied_command(int i) const;   ///< last command given, clamped [V]
  double true_volume(int i) const;       ///< [m^3]
  double true_volume_rate(int i) const;  ///< [m^3/s]
  double joint_angle(int j) const;       ///< [rad]
  double joint_rate(int j) const;        ///< [rad/s]
  double disturbance_torque(int j) const;  ///< held over the last tick [N m]
  double supply_pressure() const;        ///< compressor reservoir (or ideal) pressure [Pa]
  bool pump_on() const;
  /// Total mass drawn through the supply ports so far [kg].
  double supply_mass_used() const;

  // ---- the ODE itself, for derivative and integrator tests ----
  /// Length of the state vector: 4 per actuator [p, s, s_dot, p_filtered],
  /// 2 per joint [th, th_dot], 1 for a reservoir compressor [p_c].
  int state_size() const;
  const double* state() const;
  /// xdot = f(x) with the inputs held at the start of the next tick (the
  /// current delayed commands, no spool noise, current pump and
  /// disturbance), written in place. Returns false when a rate is not finite.
  bool Rhs(const double* x, double* xdot) const;
  /// The exact Jacobian df/dx at x under the same inputs, dense row-major
  /// (state_size()^2 entries); entries outside the sparsity pattern are 0.
  void JacobianDense(const double* x, double* jac) const;
  /// Structural non-zeros of the sparse Jacobian.
  int jacobian_nonzeros() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pneuma
