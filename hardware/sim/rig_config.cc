// The simulated rig's configuration and its YAML loader.
//
// ---------------------------------------------------------------------------
// Rig YAML reference (every key optional; SI units; defaults shown)
//
//   n_act: 40            # actuators, integer 1..64; hand mode needs an even
//                        # number (n_act 1 simulates one volume-locked chamber)
//   rate_hz: 200         # control tick rate [Hz] (> 0, <= 100000)
//   seed: 1              # integer >= 0; seeds every noise source
//   mode: hand           # hand (muscle pairs on antagonistic joints) | chamber
//                        # (volume-locked chambers, sealed unless chamber.a_seal)
//   p_room: 101325       # room / exhaust pressure [Pa] (> 0)
//   valve:               # docs/physics.md, "Valve port areas" (b is fixed at 1)
//     a_max: 8.0e-7      # open port area [m^2] (> 0)
//     a_leak: 1.0e-10    # closed port area [m^2] (> 0)
//     k: 2.5             # Gompertz growth [1/V] (> 0)
//     u0: 0.4            # port opening offset [V]
//     u_min: -5          # hardware range [V]; commands are clamped to it
//     u_max: 5           # [V], > u_min
//     spool_hz: 125      # natural frequency of the 2nd-order spool lag [Hz] (> 0)
//     spool_damping: 0.7 # damping ratio [-] (> 0)
//     noise_std: 0.02    # spool noise sigma_u at u = 0 [V] (>= 0)
//     noise_width: 0.2   # u_w: std = sigma_u exp(-(u/u_w)^2) [V] (> 0)
//   muscle:
//     a_seal: 1.0e-8     # air-seal leak to the room [m^2] (>= 0; hand mode only)
//   chamber:
//     volume: 3.527e-6   # sealed cylinder without the tube [m^3] (> 0); the
//                        # default makes 5 cm^3 with the short tube
//     a_seal: 0          # seal leak to the room [m^2] (>= 0; an aged seal)
//   tube:
//     length: 0.3        # [m] (>= 0) or the words short (0.3) | long (2.0);
//                        # adds pi (d/2)^2 L of volume and a command delay L/343 s
//     inner_diameter: 2.5e-3  # [m] (> 0)
//   joint:               # docs/physics.md, "Antagonistic joint"
//     area: 6.8e-5       # piston area [m^2]
//     r_p: 0.01          # pulley radius [m]
//     l_mid: 0.01875     # chamber length at th = 0 [m]
//     v_dead: 2.0e-6     # dead volume per chamber [m^3]
//     inertia: 5.0e-4    # [kg m^2]
//     b_j: 0.01          # viscous damping [N m s/rad]
//     k_j: 0.05          # spring [N m/rad]
//     th_max: 0.5        # end stops at +-th_max [rad]
//     stop_stiffness: 50 # end-stop spring [N m/rad] (>= 0)
//     stop_damping: 0.2  # end-stop damping beyond the limit [N m s/rad] (>= 0)
//   load:
//     inertia: 0         # extra inertia per joint [kg m^2] (>= 0)
//     stiffness: 0       # extra spring per joint [N m/rad] (>= 0)
//     disturbance_std: 0 # random disturbance torque std [N m] (>= 0; 0 off)
//     disturbance_tau: 0.05  # its correlation time [s] (> 0)
//   sensors:
//     pressure_noise_std: 500   # white noise on each reading [Pa] (>= 0)
//     pressure_cutoff_hz: 100   # first-order low-pass of the sensor [Hz] (> 0)
//     length_resolution: 5.0e-5 # length quantization [m] (>= 0; 0 exact)
//     stale_probability: 0      # chance per tick and actuator of a reading
//                               # that does not refresh [-], in [0, 1)
//   compressor:
//     model: reservoir   # reservoir (sags with air use, pump with hysteresis) | ideal
//     p_nominal: 620000  # start (and ideal) supply pressure [Pa] (> p_room)
//     reservoir_volume: 5.0e-3  # [m^3] (> 0)
//     p_on: 600000       # pump on below [Pa] (p_room < p_on < p_off)
//     p_off: 630000      # pump off above [Pa]
//     pump_mass_flow: 6.0e-3    # pump delivery while on [kg/s] (>= 0)
//   integrator:
//     method: cvodes     # cvodes (BDF + KLU) | rk4
//     rtol: 1.0e-5       # CVODES relative tolerance (> 0, <= 1e-2)
//     rk4_substeps: 200  # RK4 steps per tick, integer 1..1000000
//
// Strict: unknown or duplicate keys, a mapping where a value is expected (or
// the reverse), quoted numbers, NaN / infinity, out-of-range values, unknown
// words and malformed YAML throw std::invalid_argument "FILE: KEY: expected
// ..., got ... (line N)". Cross-field rules (u_min < u_max, p_on < p_off, an
// even n_act in hand mode...) are RigConfig::Explain()'s, reported the same way.
// ---------------------------------------------------------------------------
#include "pneuma/hardware/sim/rig_config.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <utility>
#include <vector>

#include "pneuma/common/yaml_reader.h"

namespace pneuma {

const char* RigModeName(RigMode mode) { return mode == RigMode::kHand ? "hand" : "chamber"; }
const char* CompressorModelName(CompressorModel model) {
  return model == CompressorModel::kReservoir ? "reservoir" : "ideal";
}
const char* RigIntegratorName(RigIntegrator integrator) {
  return integrator == RigIntegrator::kCvodes ? "cvodes" : "rk4";
}

RigMode ParseRigMode(const std::string& name) {
  if (name == "hand") return RigMode::kHand;
  if (name == "chamber") return RigMode::kChamber;
  throw std::invalid_argument(fmt::format("rig mode must be hand or chamber, got '{}'", name));
}

RigMode RigConfig::EffectiveMode() const {
  return (mode == RigMode::kHand && n_act == 1) ? RigMode::kChamber : mode;
}

int RigConfig::Joints() const { return EffectiveMode() == RigMode::kHand ? n_act / 2 : 0; }

RigConfig& RigConfig::WithoutNoise() {
  spool_noise_std = 0.0;
  pressure_noise_std = 0.0;
  length_resolution = 0.0;
  disturbance_std = 0.0;
  stale_probability = 0.0;
  return *this;
}

std::string RigConfig::Explain() const {
  auto finite = [](double v) { return std::isfinite(v); };
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0; };
  if (n_act < 1 || n_act > 64) return fmt::format("n_act must be in 1..64 (got {})", n_act);
  if (mode == RigMode::kHand && n_act > 1 && n_act % 2 != 0)
    return fmt::format("n_act must be even in hand mode (two muscles per joint), got {}; use mode: chamber", n_act);
  if (!pos(rate_hz) || rate_hz > 1e5) return fmt::format("rate_hz must be in (0, 100000] Hz (got {})", rate_hz);
  if (auto why = gas.Explain(); !why.empty()) return why;
  if (auto why = valve.Explain(); !why.empty()) return why;
  if (!pos(delta) || delta >= 0.4) return fmt::format("delta must be in (0, 0.4) (got {})", delta);
  if (!finite(u_min) || !finite(u_max) || !(u_min < u_max))
    return fmt::format("valve.u_min must be < valve.u_max, both finite [V] (got {}, {})", u_min, u_max);
  if (!pos(spool_frequency_hz)) return fmt::format("valve.spool_hz must be > 0 Hz (got {})", spool_frequency_hz);
  if (!pos(spool_damping)) return fmt::format("valve.spool_damping must be > 0 (got {})", spool_damping);
  if (!nonneg(spool_noise_std)) return fmt::format("valve.noise_std must be >= 0 V (got {})", spool_noise_std);
  if (!pos(spool_noise_width)) return fmt::format("valve.noise_width must be > 0 V (got {})", spool_noise_width);
  if (!nonneg(muscle_a_seal)) return fmt::format("muscle.a_seal must be >= 0 m^2 (got {})", muscle_a_seal);
  if (!pos(chamber_volume)) return fmt::format("chamber.volume must be > 0 m^3 (got {})", chamber_volume);
  if (!nonneg(chamber_a_seal)) return fmt::format("chamber.a_seal must be >= 0 m^2 (got {})", chamber_a_seal);
  if (!nonneg(tube_length) || tube_length > 100)
    return fmt::format("tube.length must be in [0, 100] m (got {})", tube_length);
  if (!pos(tube_inner_diameter) || tube_inner_diameter > 0.05)
    return fmt::format("tube.inner_diameter must be in (0, 0.05] m (got {})", tube_inner_diameter);
  if (auto why = joint.Explain(); !why.empty()) return why;
  if (!nonneg(stop_stiffness)) return fmt::format("joint.stop_stiffness must be >= 0 (got {})", stop_stiffness);
  if (!nonneg(stop_damping)) return fmt::format("joint.stop_damping must be >= 0 (got {})", stop_damping);
  if (!nonneg(load_inertia)) return fmt::format("load.inertia must be >= 0 kg m^2 (got {})", load_inertia);
  if (!nonneg(load_stiffness)) return fmt::format("load.stiffness must be >= 0 N m/rad (got {})", load_stiffness);
  if (!nonneg(disturbance_std))
    return fmt::format("load.disturbance_std must be >= 0 N m (got {})", disturbance_std);
  if (!pos(disturbance_tau)) return fmt::format("load.disturbance_tau must be > 0 s (got {})", disturbance_tau);
  if (!nonneg(pressure_noise_std))
    return fmt::format("sensors.pressure_noise_std must be >= 0 Pa (got {})", pressure_noise_std);
  if (!pos(pressure_cutoff_hz))
    return fmt::format("sensors.pressure_cutoff_hz must be > 0 Hz (got {})", pressure_cutoff_hz);
  if (!nonneg(length_resolution) || length_resolution > 1e-2)
    return fmt::format("sensors.length_resolution must be in [0, 0.01] m (got {})", length_resolution);
  if (!(stale_probability >= 0 && stale_probability < 1))
    return fmt::format("sensors.stale_probability must be in [0, 1) (got {})", stale_probability);
  if (!pos(p_room)) return fmt::format("p_room must be > 0 Pa (got {})", p_room);
  if (!pos(p_nominal) || !(p_nominal > p_room))
    return fmt::format("compressor.p_nominal must be > p_room = {} Pa (got {})", p_room, p_nominal);
  if (!pos(reservoir_volume))
    return fmt::format("compressor.reservoir_volume must be > 0 m^3 (got {})", reservoir_volume);
  if (!finite(p_on) || !finite(p_off) || !(p_room < p_on && p_on < p_off))
    return fmt::format("compressor needs p_room < p_on < p_off [Pa] (got p_on {}, p_off {})", p_on, p_off);
  if (!nonneg(pump_mass_flow))
    return fmt::format("compressor.pump_mass_flow must be >= 0 kg/s (got {})", pump_mass_flow);
  if (!pos(rtol) || rtol > 1e-2) return fmt::format("integrator.rtol must be in (0, 0.01] (got {})", rtol);
  if (rk4_substeps < 1 || rk4_substeps > 1000000)
    return fmt::format("integrator.rk4_substeps must be in 1..1000000 (got {})", rk4_substeps);
  return {};
}

// ---- YAML ---------------------------------------------------------------------

namespace {

using yaml::Bound;
using yaml::MapReader;

/// tube.length: a length or the words short / long.
void ReadTubeLength(const MapReader& tube, double& length) {
  const yaml::Entry* e = tube.Find("length");
  if (!e) return;
  if (e->value.IsScalar() && e->value.Scalar() == "short") {
    length = kShortTubeLength;
  } else if (e->value.IsScalar() && e->value.Scalar() == "long") {
    length = kLongTubeLength;
  } else if (yaml::IsNumber(e->value)) {
    tube.Number("length", length, Bound::kNonNegative, "m");
  } else {
    tube.FailAt("length", "expected a length >= 0 (m) or one of short, long, got " + yaml::Found(e->value));
  }
}

const yaml::EnumTable<RigMode> kModes = {{"hand", RigMode::kHand}, {"chamber", RigMode::kChamber}};
const yaml::EnumTable<CompressorModel> kCompressors = {{"reservoir", CompressorModel::kReservoir},
                                                       {"ideal", CompressorModel::kIdeal}};
const yaml::EnumTable<RigIntegrator> kIntegrators = {{"cvodes", RigIntegrator::kCvodes}, {"rk4", RigIntegrator::kRk4}};

RigConfig FromNode(const YAML::Node& root, const yaml::Source& src, RigConfig c) {
  const MapReader top(src, "", root, YAML::Mark::null_mark(),
                    {"n_act", "rate_hz", "seed", "mode", "p_room", "valve", "muscle", "chamber", "tube", "joint",
                     "load", "sensors", "compressor", "integrator"});
  top.Integer("n_act", c.n_act, 1, 64);
  top.Number("rate_hz", c.rate_hz, Bound::kPositive, "Hz");
  top.Seed("seed", c.seed);
  top.Enum("mode", c.mode, kModes);
  top.Number("p_room", c.p_room, Bound::kPositive, "Pa");

  const MapReader valve = top.SubOrEmpty("valve", {"a_max", "a_leak", "k", "u0", "u_min", "u_max", "spool_hz",
                                          "spool_damping", "noise_std", "noise_width"});
  valve.Number("a_max", c.valve.a_max, Bound::kPositive, "m^2");
  valve.Number("a_leak", c.valve.a_leak, Bound::kPositive, "m^2");
  valve.Number("k", c.valve.k, Bound::kPositive, "1/V");
  valve.Number("u0", c.valve.u0, Bound::kAny, "V");
  valve.Number("u_min", c.u_min, Bound::kAny, "V");
  valve.Number("u_max", c.u_max, Bound::kAny, "V");
  valve.Number("spool_hz", c.spool_frequency_hz, Bound::kPositive, "Hz");
  valve.Number("spool_damping", c.spool_damping, Bound::kPositive, "-");
  valve.Number("noise_std", c.spool_noise_std, Bound::kNonNegative, "V");
  valve.Number("noise_width", c.spool_noise_width, Bound::kPositive, "V");

  top.SubOrEmpty("muscle", {"a_seal"}).Number("a_seal", c.muscle_a_seal, Bound::kNonNegative, "m^2");
  const MapReader chamber = top.SubOrEmpty("chamber", {"volume", "a_seal"});
  chamber.Number("volume", c.chamber_volume, Bound::kPositive, "m^3");
  chamber.Number("a_seal", c.chamber_a_seal, Bound::kNonNegative, "m^2");

  const MapReader tube = top.SubOrEmpty("tube", {"length", "inner_diameter"});
  ReadTubeLength(tube, c.tube_length);
  tube.Number("inner_diameter", c.tube_inner_diameter, Bound::kPositive, "m");

  const MapReader joint = top.SubOrEmpty("joint", {"area", "r_p", "l_mid", "v_dead", "inertia", "b_j", "k_j", "th_max",
                                          "stop_stiffness", "stop_damping"});
  joint.Number("area", c.joint.area, Bound::kPositive, "m^2");
  joint.Number("r_p", c.joint.r_p, Bound::kPositive, "m");
  joint.Number("l_mid", c.joint.l_mid, Bound::kPositive, "m");
  joint.Number("v_dead", c.joint.v_dead, Bound::kPositive, "m^3");
  joint.Number("inertia", c.joint.inertia, Bound::kPositive, "kg m^2");
  joint.Number("b_j", c.joint.b_j, Bound::kNonNegative, "N m s/rad");
  joint.Number("k_j", c.joint.k_j, Bound::kNonNegative, "N m/rad");
  joint.Number("th_max", c.joint.th_max, Bound::kPositive, "rad");
  joint.Number("stop_stiffness", c.stop_stiffness, Bound::kNonNegative, "N m/rad");
  joint.Number("stop_damping", c.stop_damping, Bound::kNonNegative, "N m s/rad");

  const MapReader load = top.SubOrEmpty("load", {"inertia", "stiffness", "disturbance_std", "disturbance_tau"});
  load.Number("inertia", c.load_inertia, Bound::kNonNegative, "kg m^2");
  load.Number("stiffness", c.load_stiffness, Bound::kNonNegative, "N m/rad");
  load.Number("disturbance_std", c.disturbance_std, Bound::kNonNegative, "N m");
  load.Number("disturbance_tau", c.disturbance_tau, Bound::kPositive, "s");

  const MapReader sensors =
      top.SubOrEmpty("sensors", {"pressure_noise_std", "pressure_cutoff_hz", "length_resolution", "stale_probability"});
  sensors.Number("pressure_noise_std", c.pressure_noise_std, Bound::kNonNegative, "Pa");
  sensors.Number("pressure_cutoff_hz", c.pressure_cutoff_hz, Bound::kPositive, "Hz");
  sensors.Number("length_resolution", c.length_resolution, Bound::kNonNegative, "m");
  sensors.Number("stale_probability", c.stale_probability, Bound::kNonNegative, "-");

  const MapReader comp =
      top.SubOrEmpty("compressor", {"model", "p_nominal", "reservoir_volume", "p_on", "p_off", "pump_mass_flow"});
  comp.Enum("model", c.compressor, kCompressors);
  comp.Number("p_nominal", c.p_nominal, Bound::kPositive, "Pa");
  comp.Number("reservoir_volume", c.reservoir_volume, Bound::kPositive, "m^3");
  comp.Number("p_on", c.p_on, Bound::kPositive, "Pa");
  comp.Number("p_off", c.p_off, Bound::kPositive, "Pa");
  comp.Number("pump_mass_flow", c.pump_mass_flow, Bound::kNonNegative, "kg/s");

  const MapReader integ = top.SubOrEmpty("integrator", {"method", "rtol", "rk4_substeps"});
  integ.Enum("method", c.integrator, kIntegrators);
  integ.Number("rtol", c.rtol, Bound::kPositive, "-");
  integ.Integer("rk4_substeps", c.rk4_substeps, 1, 1000000);

  if (auto why = c.Explain(); !why.empty()) yaml::Fail(src, "", why);
  return c;
}

}  // namespace

RigConfig ParseRigConfig(const std::string& yaml_text, const std::string& origin, const RigConfig& base) {
  const yaml::Source src{origin, ""};
  const YAML::Node doc = yaml::LoadDocument(src, yaml_text, "rig settings", /*allow_empty=*/true);
  if (doc.IsNull()) {  // an empty file (blank or comments only): all defaults
    std::istringstream lines(yaml_text);
    for (std::string line; std::getline(lines, line);) {
      const auto first = line.find_first_not_of(" \t\r");
      if (first == std::string::npos || line[first] == '#' || line.compare(first, 3, "---") == 0) continue;
      yaml::Fail(src, "", "expected a mapping of rig settings at the top level, got text that is no YAML value");
    }
    if (auto why = base.Explain(); !why.empty()) yaml::Fail(src, "", why);
    return base;
  }
  return FromNode(doc, src, base);
}

RigConfig LoadRigConfig(const std::string& path) {
  std::string text, why;
  if (!yaml::ReadTextFile(path, text, why, "a rig config is a few kB"))
    throw yaml::YamlError(fmt::format("{}: cannot read the rig config file: {}", path, why));
  return ParseRigConfig(text, path);
}

}  // namespace pneuma
