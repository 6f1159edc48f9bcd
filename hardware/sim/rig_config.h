#pragma once
// Configuration of the simulated rig (docs/physics.md: "Valve port areas",
// "Chamber pressure dynamics", "Hardware the simulated rig stands in for",
// "Antagonistic joint"):
// a plain struct with documented defaults, SI units, and a strict YAML loader.
// The YAML key reference is the comment block at the top of rig_config.cc.
#include <cstdint>
#include <string>

#include "pneuma/models/gas.h"
#include "pneuma/models/joint.h"
#include "pneuma/models/valve.h"

namespace pneuma {

/// What the rig simulates.
enum class RigMode {
  kHand,     ///< muscles on antagonistic joints: actuators 2j and 2j+1 drive joint j
  kChamber,  ///< independent volume-locked (sealed) chambers: identification, single-chamber MPC
};

/// How the supply pressure p_c behaves.
enum class CompressorModel {
  kReservoir,  ///< a reservoir drained by the valves' supply ports, refilled by a pump with hysteresis
  kIdeal,      ///< p_c held at p_nominal
};

/// The integrator of the coupled plant ODE.
enum class RigIntegrator {
  kCvodes,  ///< SUNDIALS CVODES BDF + KLU on the exact sparse Jacobian (the default)
  kRk4,     ///< fixed-step RK4 with rk4_substeps per tick (a cross-check; needs fine steps)
};

/// Stable lower-case names ("hand", "chamber", ...), the YAML / CLI spellings.
const char* RigModeName(RigMode mode);
const char* CompressorModelName(CompressorModel model);
const char* RigIntegratorName(RigIntegrator integrator);
/// Inverse of RigModeName; throws std::invalid_argument listing the valid names.
RigMode ParseRigMode(const std::string& name);

/// Speed of sound in the tubes [m/s]: the transport delay is length / 343.
inline constexpr double kSpeedOfSound = 343.0;
/// Inner diameter of the default tube [m] and the short / long tube lengths [m].
inline constexpr double kTubeInnerDiameter = 2.5e-3;
inline constexpr double kShortTubeLength = 0.3;
inline constexpr double kLongTubeLength = 2.0;
/// Tube volume pi (d/2)^2 L [m^3].
constexpr double TubeVolume(double inner_diameter, double length) {
  return 3.14159265358979323846 * 0.25 * inner_diameter * inner_diameter * length;
}
/// Default sealed-cylinder volume [m^3]: 5 cm^3 including the short tube.
inline constexpr double kDefaultChamberVolume = 5.0e-6 - TubeVolume(kTubeInnerDiameter, kShortTubeLength);

/// Everything the simulated rig needs. Defaults follow the spec; SI units.
struct RigConfig {
  // ---- run ----
  int n_act = 40;          ///< actuators, 1..64; hand mode needs an even number (n_act = 1: one chamber)
  double rate_hz = 200.0;  ///< control tick rate [Hz]; the plant advances 1/rate_hz per tick
  std::uint64_t seed = 1;  ///< seeds every noise source (same seed: same run)
  RigMode mode = RigMode::kHand;

  // ---- gas and valve (docs/physics.md: "Gas constants", "Valve port areas") ----
  GasConstants gas;
  ValveParams valve;
  double delta = 0.005;           ///< regularized flow band [-] (section 2)
  double u_min = -5.0;            ///< valve hardware range, low end [V]; commands are clamped to it
  double u_max = 5.0;             ///< valve hardware range, high end [V]
  double spool_frequency_hz = 125.0;  ///< natural frequency of the 2nd-order spool lag [Hz]
  double spool_damping = 0.7;         ///< damping ratio of the spool lag [-]
  double spool_noise_std = 0.02;      ///< sigma_u: spool noise at u = 0 [V]
  double spool_noise_width = 0.2;     ///< u_w: noise std is sigma_u exp(-(u/u_w)^2) [V]

  // ---- actuators ----
  double muscle_a_seal = 1.0e-8;                  ///< air-seal leak of a muscle [m^2] (hand mode)
  double chamber_volume = kDefaultChamberVolume;  ///< sealed cylinder volume without the tube [m^3] (chamber mode)
  double chamber_a_seal = 0.0;  ///< seal leak of a chamber to the room [m^2] (chamber mode; 0: sealed)
  double tube_length = kShortTubeLength;          ///< tube length [m]: adds volume and delay length/343
  double tube_inner_diameter = kTubeInnerDiameter;  ///< [m]

  // ---- joints (hand mode, section 8) ----
  JointParams joint;
  double stop_stiffness = 50.0;  ///< end-stop spring beyond |th| = joint.th_max [N m/rad]
  double stop_damping = 0.2;     ///< end-stop damping, active beyond the limit [N m s/rad]
  double load_inertia = 0.0;     ///< extra inertia on every joint [kg m^2]
  double load_stiffness = 0.0;   ///< extra spring on every joint [N m/rad]
  double disturbance_std = 0.0;  ///< std of the random disturbance torque per joint [N m] (0: off)
  double disturbance_tau = 0.05; ///< correlation time of the disturbance (1st-order filtered noise) [s]

  // ---- sensors ----
  double pressure_noise_std = 500.0;   ///< white noise on each pressure reading [Pa]
  double pressure_cutoff_hz = 100.0;   ///< first-order low-pass of the pressure sensor [Hz]
  double length_resolution = 0.05e-3;  ///< length sensor quantization [m] (0: exact)
  double stale_probability = 0.0;      ///< chance per tick and actuator that a reading does not refresh [-]

  // ---- supply ----
  CompressorModel compressor = CompressorModel::kReservoir;
  double p_nominal = 620.0e3;         ///< compressor pressure at start (and the ideal supply) [Pa]
  double reservoir_volume = 5.0e-3;   ///< supply reservoir [m^3]
  double p_on = 600.0e3;              ///< pump switches on below this [Pa]
  double p_off = 630.0e3;             ///< pump switches off above this [Pa]
  double pump_mass_flow = 6.0e-3;     ///< pump delivery while on [kg/s] (~300 l/min free air)
  double p_room = 101.325e3;          ///< room (exhaust) pressure [Pa]

  // ---- integration ----
  RigIntegrator integrator = RigIntegrator::kCvodes;
  double rtol = 1.0e-5;   ///< CVODES relative tolerance [-] (max error vs a fine RK4 ~6 Pa)
  int rk4_substeps = 200; ///< RK4 steps per tick (integrator rk4)

  /// Hand mode with n_act = 1 means one volume-locked chamber: returns the
  /// mode actually simulated.
  RigMode EffectiveMode() const;
  /// Joints simulated (hand mode: n_act / 2; chamber mode: 0).
  int Joints() const;
  /// Tube transport delay [s] and volume [m^3].
  double TubeDelay() const { return tube_length / kSpeedOfSound; }
  double TubeVolumeM3() const { return TubeVolume(tube_inner_diameter, tube_length); }

  /// Turns every noise source off (spool, pressure, quantization,
  /// disturbance, stale readings): for deterministic physics tests.
  RigConfig& WithoutNoise();

  /// Empty when valid, else what is wrong, naming the field (YAML spelling).
  std::string Explain() const;
};

/// Loads a rig YAML file over the defaults. Strict: an unknown or duplicate
/// key, a wrong type or an out-of-range value throws std::invalid_argument
/// naming the file, the dotted key, the expected value and what was found.
/// The result passes Explain() (cross-field rules are checked too).
RigConfig LoadRigConfig(const std::string& path);
/// The same for YAML text; `origin` names it in messages.
RigConfig ParseRigConfig(const std::string& yaml_text, const std::string& origin = "<rig config>",
                         const RigConfig& base = RigConfig{});

}  // namespace pneuma
