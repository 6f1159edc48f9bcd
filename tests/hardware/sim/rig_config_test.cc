// Rig configuration: spec defaults, strict YAML (errors name file, key and
// the expected value), cross-field rules.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "pneuma/hardware/sim/rig_config.h"

namespace pneuma {
namespace {

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseRigConfig(yaml, "rig.yaml");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(RigConfig, DefaultsFollowTheSpec) {
  const RigConfig c;
  EXPECT_EQ(c.Explain(), "");
  EXPECT_EQ(c.n_act, 40);
  EXPECT_EQ(c.rate_hz, 200.0);
  EXPECT_EQ(c.mode, RigMode::kHand);
  EXPECT_EQ(c.Joints(), 20);
  EXPECT_EQ(c.valve.a_max, 8.0e-7);
  EXPECT_EQ(c.valve.k, 2.5);
  EXPECT_EQ(c.valve.u0, 0.4);
  EXPECT_EQ(c.muscle_a_seal, 1e-8);
  EXPECT_EQ(c.p_nominal, 620e3);
  EXPECT_EQ(c.p_room, 101.325e3);
  EXPECT_NEAR(c.chamber_volume + c.TubeVolumeM3(), 5e-6, 1e-15);  // 5 cm^3 incl. the short tube
  EXPECT_NEAR(c.TubeDelay(), 0.3 / 343.0, 1e-15);
  RigConfig one;
  one.n_act = 1;
  EXPECT_EQ(one.EffectiveMode(), RigMode::kChamber);
  EXPECT_EQ(one.Joints(), 0);
  EXPECT_EQ(one.Explain(), "");
}

TEST(RigConfig, YamlOverridesOnlyWhatItLists) {
  const RigConfig c = ParseRigConfig(R"(
n_act: 6
rate_hz: 500
seed: 18446744073709551615
mode: chamber
valve: {k: 3.0, u0: 0.35, spool_hz: 100, noise_std: 0}
tube: {length: long}
sensors: {pressure_noise_std: 250, length_resolution: 0}
compressor: {model: ideal, p_nominal: 600e3}
integrator: {method: rk4, rk4_substeps: 50}
load: {inertia: 1e-4, disturbance_std: 0.02}
)");
  EXPECT_EQ(c.n_act, 6);
  EXPECT_EQ(c.rate_hz, 500.0);
  EXPECT_EQ(c.seed, 18446744073709551615ull);
  EXPECT_EQ(c.mode, RigMode::kChamber);
  EXPECT_EQ(c.valve.k, 3.0);
  EXPECT_EQ(c.valve.u0, 0.35);
  EXPECT_EQ(c.valve.a_max, 8.0e-7);  // untouched
  EXPECT_EQ(c.spool_frequency_hz, 100.0);
  EXPECT_EQ(c.spool_noise_std, 0.0);
  EXPECT_EQ(c.tube_length, kLongTubeLength);
  EXPECT_EQ(c.pressure_noise_std, 250.0);
  EXPECT_EQ(c.length_resolution, 0.0);
  EXPECT_EQ(c.compressor, CompressorModel::kIdeal);
  EXPECT_EQ(c.p_nominal, 600e3);
  EXPECT_EQ(c.integrator, RigIntegrator::kRk4);
  EXPECT_EQ(c.rk4_substeps, 50);
  EXPECT_EQ(c.load_inertia, 1e-4);
  EXPECT_EQ(c.disturbance_std, 0.02);
  EXPECT_EQ(ParseRigConfig("tube: {length: 1.25}").tube_length, 1.25);
  EXPECT_EQ(ParseRigConfig("").n_act, 40);  // empty: the defaults
}

TEST(RigConfig, ErrorsNameFileKeyAndExpectation) {
  std::string e = ErrorOf("n_act: 4\nvalve:\n  kk: 2\n");
  EXPECT_NE(e.find("rig.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("valve.kk"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
  EXPECT_NE(e.find("line 3"), std::string::npos) << e;

  // Text yaml-cpp reads as no value (and whose LoadAll never returns): an error, not the defaults.
  e = ErrorOf(",A");
  EXPECT_NE(e.find("rig.yaml: malformed YAML at line 1, column 1: unexpected token"), std::string::npos) << e;
  e = ErrorOf("just words");
  EXPECT_NE(e.find("rig.yaml: expected a mapping of rig settings at the top level, got just words"), std::string::npos) << e;
  EXPECT_EQ(ParseRigConfig("# comments only\n---\n").n_act, 40);

  e = ErrorOf("rate_hz: fast");
  EXPECT_NE(e.find("rate_hz: expected a number > 0 (Hz), got fast (line 1)"), std::string::npos) << e;
  e = ErrorOf("rate_hz: '200'");
  EXPECT_NE(e.find("the string"), std::string::npos) << e;
  e = ErrorOf("n_act: 65");
  EXPECT_NE(e.find("n_act: expected an integer in [1, 64]"), std::string::npos) << e;
  e = ErrorOf("n_act: 2.5");
  EXPECT_NE(e.find("n_act"), std::string::npos) << e;
  e = ErrorOf("mode: glove");
  EXPECT_NE(e.find("mode: expected one of hand, chamber, got glove"), std::string::npos) << e;
  e = ErrorOf("tube: {length: medium}");
  EXPECT_NE(e.find("tube.length: expected a length >= 0 (m) or one of short, long, got medium"), std::string::npos) << e;
  e = ErrorOf("sensors: {pressure_noise_std: -1}");
  EXPECT_NE(e.find("sensors.pressure_noise_std: expected a number >= 0 (Pa), got -1"), std::string::npos) << e;
  e = ErrorOf("valve: {k: .nan}");
  EXPECT_NE(e.find("valve.k"), std::string::npos) << e;
  e = ErrorOf("valve: 3");
  EXPECT_NE(e.find("valve: expected a mapping"), std::string::npos) << e;
  e = ErrorOf("seed: 1\nseed: 2\n");
  EXPECT_NE(e.find("duplicate"), std::string::npos) << e;
  e = ErrorOf("[1, 2]");
  EXPECT_NE(e.find("mapping"), std::string::npos) << e;
  e = ErrorOf("valve: {k: [1");
  EXPECT_NE(e.find("malformed YAML"), std::string::npos) << e;
  // Cross-field rules.
  e = ErrorOf("n_act: 5");
  EXPECT_NE(e.find("even"), std::string::npos) << e;
  e = ErrorOf("compressor: {p_on: 640000}");
  EXPECT_NE(e.find("p_on < p_off"), std::string::npos) << e;
  e = ErrorOf("valve: {u_min: 1, u_max: 1}");
  EXPECT_NE(e.find("u_min"), std::string::npos) << e;
  EXPECT_EQ(ErrorOf("mode: chamber\nn_act: 5"), "");
}

TEST(RigConfig, LoadsAFileAndNamesItInErrors) {
  namespace fs = std::filesystem;
  const fs::path path = fs::temp_directory_path() / ("pneuma_rig_config_" + std::to_string(::getpid()) + ".yaml");
  {
    std::ofstream out(path);
    out << "n_act: 2\nload: {stiffness: 0.1}\n";
  }
  const RigConfig c = LoadRigConfig(path.string());
  EXPECT_EQ(c.n_act, 2);
  EXPECT_EQ(c.load_stiffness, 0.1);
  {
    std::ofstream out(path);
    out << "load: {stifness: 0.1}\n";
  }
  try {
    LoadRigConfig(path.string());
    ADD_FAILURE() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(path.string() + ": load.stifness"), std::string::npos) << e.what();
  }
  fs::remove(path);
  EXPECT_THROW(LoadRigConfig(path.string()), std::invalid_argument);
}

}  // namespace
}  // namespace pneuma
