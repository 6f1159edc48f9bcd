// The YAML problem file loader (problems/problem_file.h): the spec's example,
// the round trip through ProblemConfigToYaml, every error case, the shipped
// example files under tests/testdata/problems/.
#include "pneuma/problems/problem_file.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <iterator>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"

namespace pneuma {
namespace {

namespace fs = std::filesystem;

const std::string kTestData = std::string(PNEUMA_SOURCE_DIR) + "/tests/testdata/problems/";

// Every field of ProblemConfig, so a field the writer or the reader forgets fails here.
void ExpectSameConfig(const ProblemConfig& a, const ProblemConfig& b) {
#define PNEUMA_SAME(field) EXPECT_EQ(a.field, b.field) << #field
  PNEUMA_SAME(name);
  PNEUMA_SAME(description);
  PNEUMA_SAME(model);
  PNEUMA_SAME(parametric.c2);
  PNEUMA_SAME(parametric.c3);
  PNEUMA_SAME(parametric.c4);
  PNEUMA_SAME(parametric.c5);
  PNEUMA_SAME(parametric.c6);
  PNEUMA_SAME(parametric.c7);
  PNEUMA_SAME(parametric.c8);
  PNEUMA_SAME(parametric.c9);
  PNEUMA_SAME(parametric.cg);
  PNEUMA_SAME(thinplate.gas.kappa);
  PNEUMA_SAME(thinplate.gas.R);
  PNEUMA_SAME(thinplate.gas.M);
  PNEUMA_SAME(thinplate.gas.T);
  PNEUMA_SAME(thinplate.gas.C);
  PNEUMA_SAME(thinplate.gas.Z);
  PNEUMA_SAME(thinplate.valve.a_max);
  PNEUMA_SAME(thinplate.valve.a_leak);
  PNEUMA_SAME(thinplate.valve.b);
  PNEUMA_SAME(thinplate.valve.k);
  PNEUMA_SAME(thinplate.valve.u0);
  PNEUMA_SAME(thinplate.delta);
  PNEUMA_SAME(thinplate.a_seal);
  PNEUMA_SAME(joint.area);
  PNEUMA_SAME(joint.r_p);
  PNEUMA_SAME(joint.l_mid);
  PNEUMA_SAME(joint.v_dead);
  PNEUMA_SAME(joint.inertia);
  PNEUMA_SAME(joint.b_j);
  PNEUMA_SAME(joint.k_j);
  PNEUMA_SAME(joint.th_max);
  PNEUMA_SAME(integrator.kind);
  PNEUMA_SAME(integrator.substeps);
  PNEUMA_SAME(integrator.rtol);
  PNEUMA_SAME(integrator.atol);
  PNEUMA_SAME(joint_substeps);
  PNEUMA_SAME(volume.volume_cm3);
  PNEUMA_SAME(volume.moving);
  PNEUMA_SAME(volume.base_cm3);
  PNEUMA_SAME(volume.area_m2);
  PNEUMA_SAME(volume.l_mid_mm);
  PNEUMA_SAME(volume.l_amp_mm);
  PNEUMA_SAME(volume.freq_hz);
  PNEUMA_SAME(pc_kPa);
  PNEUMA_SAME(pr_kPa);
  PNEUMA_SAME(N);
  PNEUMA_SAME(dt);
  PNEUMA_SAME(t0);
  PNEUMA_SAME(x0_p_kPa);
  PNEUMA_SAME(x0_w);
  PNEUMA_SAME(x0_th);
  PNEUMA_SAME(x0_th_dot);
  PNEUMA_SAME(reference.kind);
  PNEUMA_SAME(reference.offset);
  PNEUMA_SAME(reference.amplitude);
  PNEUMA_SAME(reference.freq_hz);
  PNEUMA_SAME(reference.phase_rad);
  PNEUMA_SAME(reference.low);
  PNEUMA_SAME(reference.high);
  PNEUMA_SAME(reference.hold_s);
  PNEUMA_SAME(reference.cutoff_hz);
  PNEUMA_SAME(reference.mean_interval_s);
  PNEUMA_SAME(reference.seed);
  PNEUMA_SAME(reference.times_s);
  PNEUMA_SAME(reference.levels);
  PNEUMA_SAME(cost.penalty);
  PNEUMA_SAME(cost.alpha_p);
  PNEUMA_SAME(cost.alpha_u);
  PNEUMA_SAME(cost.alpha_w);
  PNEUMA_SAME(cost.eps_p);
  PNEUMA_SAME(cost.eps_u);
  PNEUMA_SAME(cost.udes);
  PNEUMA_SAME(cost.alpha_th);
  PNEUMA_SAME(cost.alpha_cc);
  PNEUMA_SAME(u_min);
  PNEUMA_SAME(u_max);
  PNEUMA_SAME(constraints.has_p_max);
  PNEUMA_SAME(constraints.p_max_kPa);
  PNEUMA_SAME(constraints.has_du_max);
  PNEUMA_SAME(constraints.du_max);
  PNEUMA_SAME(hand);
  PNEUMA_SAME(hand_config.n_act);
  PNEUMA_SAME(hand_config.seed);
#undef PNEUMA_SAME
}

/// The ProblemFileError message of parsing `text` ("" when it parses).
std::string ErrorOf(const std::string& text, const std::string& origin = "bad.yaml") {
  try {
    ParseProblemYaml(text, origin);
  } catch (const ProblemFileError& e) {
    return e.what();
  }
  return "";
}

std::string LoadErrorOf(const std::string& path) {
  try {
    LoadProblemFile(path);
  } catch (const ProblemFileError& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_CONTAINS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << "message: " << (haystack)

/// A fresh directory under the system temp dir, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("pneuma_pf_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  std::string Write(const std::string& rel, const std::string& text) const {
    const fs::path p = path_ / rel;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p.string();
  }

 private:
  fs::path path_;
};

// ---- the spec's example ---------------------------------------------------------

TEST(ProblemFile, SpecExampleYieldsExactlyItsValues) {
  const ProblemConfig c = LoadProblemFile(kTestData + "chamber_spec_example.yaml");
  EXPECT_EQ(c.model, ModelKind::kParametric);
  EXPECT_FALSE(c.hand);
  EXPECT_EQ(c.parametric.c2, -0.0330);
  EXPECT_EQ(c.parametric.c3, 15.210);
  EXPECT_EQ(c.parametric.c4, 1715.8);
  EXPECT_EQ(c.parametric.c5, 0.0);
  EXPECT_EQ(c.parametric.c6, 0.0);
  EXPECT_EQ(c.parametric.c7, 55.233);
  EXPECT_EQ(c.parametric.c8, 0.19238);
  EXPECT_EQ(c.parametric.c9, 3.2193);
  EXPECT_EQ(c.parametric.cg, 0.08124);
  EXPECT_EQ(c.volume.volume_cm3, 5.0);
  EXPECT_FALSE(c.volume.moving);
  EXPECT_EQ(c.pc_kPa, 620.0);
  EXPECT_EQ(c.pr_kPa, 101.325);
  EXPECT_EQ(c.N, 100);
  EXPECT_EQ(c.dt, 0.005);
  EXPECT_EQ(c.x0_p_kPa, 101.325);
  EXPECT_EQ(c.x0_w, 0.0);
  EXPECT_EQ(c.reference.kind, ReferenceKind::kSine);
  EXPECT_EQ(c.reference.offset, 350.0);
  EXPECT_EQ(c.reference.amplitude, 150.0);
  EXPECT_EQ(c.reference.freq_hz, 2.0);
  EXPECT_EQ(c.reference.phase_rad, 0.0);
  EXPECT_EQ(c.cost.alpha_p, 1.0);
  EXPECT_EQ(c.cost.alpha_u, 1.0e-4);
  EXPECT_EQ(c.cost.alpha_w, 1.0e-4);
  EXPECT_EQ(c.cost.penalty, Penalty::kSmoothAbs);
  EXPECT_EQ(c.cost.eps_p, 1.0e-3);
  EXPECT_EQ(c.cost.eps_u, 1.0e-2);
  EXPECT_EQ(c.cost.udes, 0.0);
  EXPECT_EQ(c.u_min, -2.0);
  EXPECT_EQ(c.u_max, 2.0);
  EXPECT_FALSE(c.constraints.has_p_max);
  EXPECT_FALSE(c.constraints.has_du_max);
  // A file's problem is named after the file unless it says otherwise.
  EXPECT_EQ(c.name, "chamber_spec_example");
}

TEST(ProblemFile, KeysNotGivenComeFromTheBaseProblem) {
  ProblemConfig expect = ShippedProblemConfig("chamber-steps");
  const ProblemConfig c = ParseProblemYaml("problem: chamber-steps\nhorizon: {N: 7}\n", "t.yaml");
  expect.N = 7;
  ExpectSameConfig(expect, c);
  // No `problem:` key: chamber-sine.
  ExpectSameConfig(ShippedProblemConfig("chamber-sine"), ParseProblemYaml("horizon: {}\n", "t.yaml"));
}

TEST(ProblemFile, NameAndDescriptionKeysOverrideTheDefaults) {
  const ProblemConfig c = ParseProblemYaml("name: my-run\ndescription: \"a 'study'\"\n", "t.yaml");
  EXPECT_EQ(c.name, "my-run");
  EXPECT_EQ(c.description, "a 'study'");
}

TEST(ProblemFile, PresenceOfConstraintAndMotionKeysTurnsThemOn) {
  const ProblemConfig c = ParseProblemYaml(
      "model: {motion: {l_amp_mm: 5}}\nconstraints: {p_max_kPa: 500, du_max: 0.25}\n", "t.yaml");
  EXPECT_TRUE(c.volume.moving);
  EXPECT_EQ(c.volume.l_amp_mm, 5.0);
  EXPECT_TRUE(c.constraints.has_p_max);
  EXPECT_EQ(c.constraints.p_max_kPa, 500.0);
  EXPECT_TRUE(c.constraints.has_du_max);
  EXPECT_EQ(c.constraints.du_max, 0.25);
  // motion.enabled: false switches the moving piston of muscle-moving off.
  const ProblemConfig f = ParseProblemYaml("problem: muscle-moving\nmodel: {motion: {enabled: false}}\n", "t.yaml");
  EXPECT_FALSE(f.volume.moving);
}

TEST(ProblemFile, SubstepsGoToTheModelInUse) {
  EXPECT_EQ(ParseProblemYaml("problem: chamber-thinplate\nmodel: {substeps: 3}\n", "t").integrator.substeps, 3);
  EXPECT_EQ(ParseProblemYaml("problem: chamber-sine\nmodel: {kind: thinplate, substeps: 3}\n", "t").integrator.substeps, 3);
  const ProblemConfig autod = ParseProblemYaml("problem: chamber-sine\nmodel: {kind: thinplate, substeps: auto}\n", "t");
  EXPECT_EQ(autod.integrator.substeps, kSubstepsAuto);
  EXPECT_EQ(autod.ThinPlateSubsteps(), 3);
  EXPECT_NE(ProblemConfigToYaml(autod).find("substeps: auto"), std::string::npos);
  const ProblemConfig j = ParseProblemYaml("problem: joint-1dof\nmodel: {substeps: 9}\n", "t");
  EXPECT_EQ(j.joint_substeps, 9);
  EXPECT_EQ(j.integrator.substeps, ShippedProblemConfig("joint-1dof").integrator.substeps);
}

TEST(ProblemFile, JointReferenceTakesRadianKeys) {
  const ProblemConfig c =
      ParseProblemYaml("problem: joint-1dof\nreference: {offset_rad: 0.1, amplitude_rad: 0.2}\n", "j.yaml");
  EXPECT_EQ(c.reference.offset, 0.1);
  EXPECT_EQ(c.reference.amplitude, 0.2);
}

TEST(ProblemFile, SwitchingToTheJointReplacesThePressureReference) {
  // chamber-sine's 350 +- 150 kPa must not become 350 +- 150 rad.
  const ProblemConfig c = ParseProblemYaml("model: {kind: joint}\n", "j.yaml");
  EXPECT_EQ(c.model, ModelKind::kJoint);
  const ReferenceConfig& joint_ref = ShippedProblemConfig("joint-1dof").reference;
  EXPECT_EQ(c.reference.offset, joint_ref.offset);
  EXPECT_EQ(c.reference.amplitude, joint_ref.amplitude);
  EXPECT_NO_THROW(BuildProblem(c));
  const ProblemConfig back = ParseProblemYaml("problem: joint-1dof\nmodel: {kind: parametric}\n", "c.yaml");
  EXPECT_EQ(back.reference.offset, ShippedProblemConfig("chamber-sine").reference.offset);
}

TEST(ProblemFile, ParamsFileKeysAreOverriddenByModelParams) {
  TempDir dir;
  dir.Write("fits/fit.yaml", "c3: 14.0\nc9: 3.0\n");
  const std::string path = dir.Write("problem.yaml", "model:\n  params_file: fits/fit.yaml\n  params: {c9: 4.0}\n");
  const ProblemConfig c = LoadProblemFile(path);
  EXPECT_EQ(c.parametric.c3, 14.0);
  EXPECT_EQ(c.parametric.c9, 4.0);
  EXPECT_EQ(c.parametric.c4, ParametricParams{}.c4);
}

TEST(ProblemFile, ParamsFileResolvesRelativeToTheProblemFile) {
  TempDir dir;
  // The params file sits next to the problem file, in a directory that is not
  // the current one: a cwd-relative lookup would not find it.
  dir.Write("studies/params.yaml", "params: {c2: -0.05, c7: 50.0}\n");
  const std::string path = dir.Write("studies/run.yaml", "model: {params_file: params.yaml}\n");
  ASSERT_FALSE(fs::exists("params.yaml"));
  const ProblemConfig c = LoadProblemFile(path);
  EXPECT_EQ(c.parametric.c2, -0.05);
  EXPECT_EQ(c.parametric.c7, 50.0);
  // Text without a file: relative to the directory given (the current one by default).
  const ProblemConfig t =
      ParseProblemYaml("model: {params_file: params.yaml}\n", "text", (dir.path() / "studies").string());
  EXPECT_EQ(t.parametric.c2, -0.05);
  EXPECT_CONTAINS(ErrorOf("model: {params_file: params.yaml}\n"), "model.params_file");
}

TEST(ProblemFile, ParamsFileErrorsNameTheParamsFile) {
  TempDir dir;
  dir.Write("p.yaml", "params: {c3: fast}\n");
  const std::string path = dir.Write("run.yaml", "model: {params_file: p.yaml}\n");
  const std::string msg = LoadErrorOf(path);
  EXPECT_CONTAINS(msg, "p.yaml: params.c3: expected a number >= 0");
  EXPECT_CONTAINS(msg, "got fast");
  EXPECT_CONTAINS(msg, "run.yaml");  // which problem file named it
  dir.Write("q.yaml", "c3: 1\nc33: 2\n");
  const std::string path2 = dir.Write("run2.yaml", "model: {params_file: q.yaml}\n");
  EXPECT_CONTAINS(LoadErrorOf(path2), "q.yaml: c33: unknown key");
}

TEST(ProblemFile, ParamsFileMissing) {
  TempDir dir;
  const std::string path = dir.Write("run.yaml", "problem: chamber-sine\nmodel:\n  params_file: nope.yaml\n");
  const std::string msg = LoadErrorOf(path);
  EXPECT_CONTAINS(msg, "run.yaml: model.params_file: cannot read");
  EXPECT_CONTAINS(msg, (dir.path() / "nope.yaml").string());
  EXPECT_CONTAINS(msg, "no such file");
  EXPECT_CONTAINS(msg, "(line 3)");
}

// ---- round trip -----------------------------------------------------------------

TEST(ProblemFile, EveryShippedProblemRoundTrips) {
  for (const auto& p : ShippedProblems()) {
    SCOPED_TRACE(p.name);
    const ProblemConfig c = ShippedProblemConfig(p.name);
    const std::string yaml = ProblemConfigToYaml(c);
    ProblemConfig back;
    ASSERT_NO_THROW(back = ParseProblemYaml(yaml, p.name + ".yaml")) << yaml;
    ExpectSameConfig(c, back);
  }
}

TEST(ProblemFile, ModifiedChamberConfigRoundTripsExactly) {
  ProblemConfig c = ShippedProblemConfig("chamber-sine");
  c.name = "odd \"name\"\twith\\escapes";
  c.description = "line one\nline two: {not, a, map}";
  c.model = ModelKind::kThinPlate;
  c.parametric.c2 = -0.1 / 3;
  c.parametric.c5 = 1e-3;
  c.parametric.c6 = 0.01;
  c.thinplate.gas.T = 300.123456789;
  c.thinplate.valve.u0 = 0.1 + 0.2;  // not a short decimal
  c.thinplate.a_seal = 3.3e-9;
  c.thinplate.delta = 0.0042;
  c.joint.k_j = 0.07;
  c.integrator.kind = Integrator::kCvodes;
  c.integrator.substeps = 17;
  c.integrator.rtol = 1e-9;
  c.integrator.atol = 5e-3;
  c.volume.moving = true;
  c.volume.base_cm3 = 2.75;
  c.volume.l_amp_mm = 12.5;
  c.volume.volume_cm3 = 7.25;
  c.pc_kPa = 600.5;
  c.pr_kPa = 99.0;
  c.N = 33;
  c.dt = 0.004;
  c.t0 = 1.0 / 7.0;
  c.x0_p_kPa = 250;
  c.x0_w = -0.125;
  c.x0_th = 0.01;
  c.x0_th_dot = -0.02;
  c.reference.kind = ReferenceKind::kLevels;
  c.reference.times_s = {0.0, 0.05, 0.125};
  c.reference.levels = {150, 400, 275.5};
  c.reference.seed = 18446744073709551615ull;
  c.reference.mean_interval_s = 0.3;
  c.reference.phase_rad = -1e-300;
  c.cost.penalty = Penalty::kSmoothAbs;
  c.cost.alpha_p = 2.5;
  c.cost.udes = 0.05;
  c.cost.alpha_cc = 0;
  c.u_min = -1.25;
  c.u_max = 1.75;
  c.constraints.has_p_max = true;
  c.constraints.p_max_kPa = 580;
  c.constraints.has_du_max = true;
  c.constraints.du_max = 0.3;
  const std::string yaml = ProblemConfigToYaml(c);
  ProblemConfig back;
  ASSERT_NO_THROW(back = ParseProblemYaml(yaml, "rt.yaml")) << yaml;
  ExpectSameConfig(c, back);
}

TEST(ProblemFile, ModifiedJointAndHandConfigsRoundTrip) {
  ProblemConfig j = ShippedProblemConfig("joint-1dof");
  j.name = "joint-variant";
  j.joint_substeps = 7;
  j.joint.inertia = 7e-4;
  j.reference.kind = ReferenceKind::kJump;
  j.reference.low = -0.4;
  j.reference.high = 0.45;
  j.reference.amplitude = 0.1;
  j.cost.alpha_th = 12;
  j.x0_th = 0.2;
  ProblemConfig jb;
  ASSERT_NO_THROW(jb = ParseProblemYaml(ProblemConfigToYaml(j), "j.yaml")) << ProblemConfigToYaml(j);
  ExpectSameConfig(j, jb);

  ProblemConfig h = ShippedProblemConfig("hand-40");
  h.name = "hand-variant";
  h.hand_config.n_act = 12;
  h.hand_config.seed = 99;
  h.cost.penalty = Penalty::kSmoothAbs;
  h.N = 20;
  h.constraints.has_du_max = true;
  h.constraints.du_max = 0.5;
  ProblemConfig hb;
  ASSERT_NO_THROW(hb = ParseProblemYaml(ProblemConfigToYaml(h), "h.yaml")) << ProblemConfigToYaml(h);
  ExpectSameConfig(h, hb);
}

TEST(ProblemFile, WrittenFileLoadsFromDisk) {
  TempDir dir;
  ProblemConfig c = ShippedProblemConfig("chamber-random");
  c.reference.seed = 5;
  const std::string path = dir.Write("written.yaml", ProblemConfigToYaml(c));
  ExpectSameConfig(c, LoadProblemFile(path));  // name and description are in the file
}

// ---- errors: one test per case ------------------------------------------------------

TEST(ProblemFileErrors, UnknownKey) {
  const std::string msg = ErrorOf("horizon: {N: 100, dtt: 0.005}\n");
  EXPECT_CONTAINS(msg, "bad.yaml: horizon.dtt: unknown key");
  EXPECT_CONTAINS(msg, "did you mean 'dt'?");
  EXPECT_CONTAINS(msg, "N, dt, t0");
  EXPECT_CONTAINS(ErrorOf("modle: {}\n"), "bad.yaml: modle: unknown key");
  EXPECT_CONTAINS(ErrorOf("model: {thinplate: {valve: {a_mx: 1}}}\n"), "bad.yaml: model.thinplate.valve.a_mx: unknown key");
  EXPECT_CONTAINS(ErrorOf("model: {params: {c1: 1}}\n"), "model.params.c1: unknown key");
}

TEST(ProblemFileErrors, WrongType) {
  EXPECT_CONTAINS(ErrorOf("horizon: {dt: fast}\n"), "bad.yaml: horizon.dt: expected a number > 0 (s), got fast");
  // A quoted number is a string in YAML.
  EXPECT_CONTAINS(ErrorOf("horizon: {dt: \"0.005\"}\n"), "horizon.dt: expected a number > 0 (s), got the string \"0.005\"");
  EXPECT_CONTAINS(ErrorOf("horizon: {dt: {a: 1}}\n"), "horizon.dt: expected a number > 0 (s), got a mapping");
  EXPECT_CONTAINS(ErrorOf("horizon: {dt: [1]}\n"), "got a sequence");
  EXPECT_CONTAINS(ErrorOf("horizon: {dt: }\n"), "horizon.dt: expected a number > 0 (s), got nothing (null)");
  EXPECT_CONTAINS(ErrorOf("horizon: 5\n"), "bad.yaml: horizon: expected a mapping with keys N, dt, t0, got 5");
  EXPECT_CONTAINS(ErrorOf("reference: {times_s: 0.5}\n"), "reference.times_s: expected a sequence of numbers");
  EXPECT_CONTAINS(ErrorOf("reference: {times_s: [0, x]}\n"), "reference.times_s[1]: expected a number (s), got x");
  EXPECT_CONTAINS(ErrorOf("model: {motion: {enabled: 1}}\n"), "model.motion.enabled: expected true or false, got 1");
}

TEST(ProblemFileErrors, NonIntegerWhereAnIntegerIsExpected) {
  EXPECT_CONTAINS(ErrorOf("horizon: {N: 100.5}\n"), "bad.yaml: horizon.N: expected an integer in [1, 1000000], got 100.5");
  EXPECT_CONTAINS(ErrorOf("horizon: {N: 1e2}\n"), "horizon.N: expected an integer");
  EXPECT_CONTAINS(ErrorOf("problem: chamber-thinplate\nmodel: {substeps: 2.0}\n"), "model.substeps: expected an integer");
  EXPECT_CONTAINS(ErrorOf("problem: chamber-thinplate\nmodel: {substeps: fast}\n"),
                  "model.substeps: expected an integer in 1 .. 100000 or auto, got fast");
  EXPECT_CONTAINS(ErrorOf("problem: joint-1dof\nmodel: {substeps: auto}\n"), "(auto is for the thin-plate chamber)");
  EXPECT_CONTAINS(ErrorOf("reference: {seed: -1}\n"), "reference.seed: expected an integer in [0, 2^64 - 1], got -1");
  EXPECT_CONTAINS(ErrorOf("reference: {seed: 18446744073709551616}\n"), "reference.seed: expected an integer");
  EXPECT_CONTAINS(ErrorOf("problem: hand-40\nhand: {n_act: 4.5}\n"), "hand.n_act: expected an integer in [1, 64], got 4.5");
  EXPECT_CONTAINS(ErrorOf("problem: hand-40\nhand: {n_act: 65}\n"), "hand.n_act: expected an integer in [1, 64], got 65");
  EXPECT_CONTAINS(ErrorOf("horizon: {N: 99999999999999999999}\n"), "horizon.N: expected an integer");
}

TEST(ProblemFileErrors, NaNAndInfinity) {
  EXPECT_CONTAINS(ErrorOf("supply: {pc_kPa: .nan}\n"), "bad.yaml: supply.pc_kPa: expected a finite number > 0 (kPa, absolute), got .nan");
  EXPECT_CONTAINS(ErrorOf("bounds: {u_max: .inf}\n"), "bad.yaml: bounds.u_max: expected a finite number (V), got .inf");
  EXPECT_CONTAINS(ErrorOf("bounds: {u_min: -.Inf}\n"), "bounds.u_min: expected a finite number");
  EXPECT_CONTAINS(ErrorOf("cost: {udes: 1e999}\n"), "cost.udes: expected a finite number (V), got 1e999");
  EXPECT_CONTAINS(ErrorOf("reference: {levels_kPa: [1, .NaN]}\n"), "reference.levels_kPa[1]: expected a finite number");
}

TEST(ProblemFileErrors, DtNotPositive) {
  const std::string msg = ErrorOf("horizon: {dt: -1}\n");
  EXPECT_CONTAINS(msg, "bad.yaml: horizon.dt: expected a number > 0 (s), got -1");
  EXPECT_CONTAINS(msg, "(line 1)");
  EXPECT_CONTAINS(ErrorOf("horizon: {dt: 0}\n"), "horizon.dt: expected a number > 0 (s), got 0");
}

TEST(ProblemFileErrors, HorizonBelowOne) {
  EXPECT_CONTAINS(ErrorOf("horizon: {N: 0}\n"), "bad.yaml: horizon.N: expected an integer in [1, 1000000], got 0");
  EXPECT_CONTAINS(ErrorOf("horizon: {N: -3}\n"), "horizon.N: expected an integer in [1, 1000000], got -3");
}

TEST(ProblemFileErrors, UMinNotBelowUMax) {
  const std::string msg = ErrorOf("bounds: {u_min: 1.0, u_max: -1.0}\n");
  EXPECT_CONTAINS(msg, "bad.yaml: bounds.u_min/u_max: expected finite u_min < u_max, got 1 and -1");
  EXPECT_CONTAINS(ErrorOf("bounds: {u_min: 0.5, u_max: 0.5}\n"), "bounds.u_min/u_max: expected finite u_min < u_max");
}

TEST(ProblemFileErrors, NegativeVolume) {
  EXPECT_CONTAINS(ErrorOf("model: {volume_cm3: -5}\n"), "bad.yaml: model.volume_cm3: expected a number > 0 (cm^3), got -5");
  EXPECT_CONTAINS(ErrorOf("model: {motion: {base_cm3: -1}}\n"), "model.motion.base_cm3: expected a number > 0 (cm^3), got -1");
  EXPECT_CONTAINS(ErrorOf("problem: joint-1dof\nmodel: {joint: {v_dead: -2e-6}}\n"),
                  "model.joint.v_dead: expected a number > 0 (m^3), got -2e-6");
}

TEST(ProblemFileErrors, SupplyNotAboveRoom) {
  const std::string msg = ErrorOf("supply: {pc_kPa: 90, pr_kPa: 101.325}\n");
  EXPECT_CONTAINS(msg, "bad.yaml: supply.pc_kPa: expected > supply.pr_kPa (101.325 kPa), got 90");
  EXPECT_CONTAINS(ErrorOf("supply: {pr_kPa: 0}\n"), "supply.pr_kPa: expected a number > 0 (kPa, absolute), got 0");
}

TEST(ProblemFileErrors, UnknownPenalty) {
  const std::string msg = ErrorOf("cost: {penalty: huber}\n");
  EXPECT_CONTAINS(msg, "bad.yaml: cost.penalty: expected one of quadratic, smooth_abs, got huber");
  EXPECT_CONTAINS(ErrorOf("model: {kind: thin-plate}\n"), "model.kind: expected one of parametric, thinplate, joint, got thin-plate");
  EXPECT_CONTAINS(ErrorOf("model: {integrator: euler}\n"), "model.integrator: expected one of rk4, cvodes, got euler");
  EXPECT_CONTAINS(ErrorOf("reference: {kind: square}\n"), "reference.kind: expected one of sine, steps, random, levels, jump");
}

TEST(ProblemFileErrors, UnknownBaseProblem) {
  const std::string msg = ErrorOf("problem: chamber-cosine\n");
  EXPECT_CONTAINS(msg, "bad.yaml: problem: unknown problem 'chamber-cosine'");
  for (const auto& p : ShippedProblems()) EXPECT_CONTAINS(msg, p.name);
  EXPECT_CONTAINS(ErrorOf("problem: {a: 1}\n"), "problem: expected a shipped problem name, got a mapping");
}

TEST(ProblemFileErrors, MalformedYaml) {
  const std::string msg = ErrorOf("problem: chamber-sine\nhorizon: {N: 100, dt: 0.005\nbounds: {u_min: -2}\n");
  EXPECT_CONTAINS(msg, "bad.yaml: malformed YAML at line ");
  EXPECT_CONTAINS(ErrorOf("a: 1\n  b: 2\n"), "malformed YAML at line 2");
  EXPECT_CONTAINS(ErrorOf("horizon: {N: *anchor}\n"), "malformed YAML at line 1");
}

TEST(ProblemFileErrors, MissingFile) {
  const std::string msg = LoadErrorOf("/nonexistent/dir/missing.yaml");
  EXPECT_CONTAINS(msg, "/nonexistent/dir/missing.yaml: cannot read the problem file: no such file");
  TempDir dir;
  EXPECT_CONTAINS(LoadErrorOf(dir.path().string()), "it is a directory");
}

// Issue 16: a 16.7 MB file whose description is one long flow sequence took
// 3.9 GB and 28 s before its error. It is now refused from the event stream,
// before yaml-cpp builds a tree, with the memory of the text itself.
TEST(ProblemFileErrors, HugeFlowSequenceIsRefusedWithBoundedMemory) {
  TempDir dir;
  std::string text = "problem: chamber-sine\ndescription: [";
  while (text.size() < 16700000) text += "1, ";
  text += "1]\n";
  const std::string path = dir.Write("huge.yaml", text);
  text = std::string();
  const std::string msg = LoadErrorOf(path);
  EXPECT_CONTAINS(msg, path + ": YAML too large at line 2: expected at most 100000 values");
  rusage ru{};
  ASSERT_EQ(::getrusage(RUSAGE_SELF, &ru), 0);
  EXPECT_LT(ru.ru_maxrss, 200 * 1024) << "peak RSS [kB]";  // Linux: kilobytes
}

TEST(ProblemFileErrors, OnlyRegularFilesAreRead) {
  TempDir dir;
  const fs::path fifo = dir.path() / "fifo.yaml";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_CONTAINS(LoadErrorOf(fifo.string()), "fifo.yaml: cannot read the problem file: not a regular file");
  EXPECT_CONTAINS(LoadErrorOf("/dev/zero"), "/dev/zero: cannot read the problem file: not a regular file");
  const std::string big = dir.Write("big.yaml", "");
  fs::resize_file(big, (16u << 20) + 1);
  EXPECT_CONTAINS(LoadErrorOf(big), "cannot read the problem file: file too large (16777217 bytes");
}

TEST(ProblemFileErrors, EmptyDocument) {
  EXPECT_CONTAINS(ErrorOf(""), "bad.yaml: empty document");
  EXPECT_CONTAINS(ErrorOf("# nothing but a comment\n"), "bad.yaml: empty document");
  EXPECT_CONTAINS(ErrorOf("~\n"), "bad.yaml: empty document");
  EXPECT_CONTAINS(ErrorOf("- 1\n- 2\n"), "bad.yaml: expected a mapping of problem keys");
  EXPECT_CONTAINS(ErrorOf("a: 1\n---\nb: 2\n"), "expected one YAML document, got 2");
}

TEST(ProblemFileErrors, DuplicateKey) {
  const std::string msg = ErrorOf("horizon:\n  N: 100\n  N: 50\n");
  EXPECT_CONTAINS(msg, "bad.yaml: horizon.N: duplicate key (first given on line 2) (line 3)");
  EXPECT_CONTAINS(ErrorOf("cost: {}\ncost: {}\n"), "bad.yaml: cost: duplicate key");
}

TEST(ProblemFileErrors, HandKeysNeedTheHandProblem) {
  EXPECT_CONTAINS(ErrorOf("problem: chamber-sine\nhand: {n_act: 4}\n"),
                  "bad.yaml: hand: only valid with problem: hand-40 (the base here is chamber-sine)");
  EXPECT_CONTAINS(ErrorOf("problem: hand-40\nmodel: {kind: joint}\n"), "model.kind: expected parametric or thinplate for hand-40");
  EXPECT_CONTAINS(ErrorOf("problem: hand-40\nreference: {kind: sine}\n"), "reference: not used by hand-40");
  EXPECT_CONTAINS(ErrorOf("problem: hand-40\nmodel: {volume_cm3: 4}\n"), "model.volume_cm3: not used by hand-40");
}

TEST(ProblemFileErrors, ReferenceUnitsFollowTheModel) {
  EXPECT_CONTAINS(ErrorOf("problem: joint-1dof\nreference: {offset_kPa: 350}\n"),
                  "bad.yaml: reference.offset_kPa: the joint model (joint-1dof) tracks the angle th: use reference.offset_rad");
  EXPECT_CONTAINS(ErrorOf("reference: {amplitude_rad: 0.1}\n"),
                  "bad.yaml: reference.amplitude_rad: this chamber model tracks the pressure p: use reference.amplitude_kPa");
  EXPECT_CONTAINS(ErrorOf("model: {kind: joint}\nreference: {levels_kPa: [1]}\n"), "reference.levels_kPa: the joint model");
}

TEST(ProblemFileErrors, JointReferenceBeyondTheAngleLimit) {
  EXPECT_CONTAINS(ErrorOf("problem: joint-1dof\nreference: {offset_rad: 0.4, amplitude_rad: 0.3}\n"),
                  "reference.offset_rad/amplitude_rad: expected a joint angle reference within +-model.joint.th_max = 0.5 rad");
  // Step bounds beyond the joint's travel are caught too.
  EXPECT_CONTAINS(ErrorOf("problem: joint-1dof\nreference: {kind: steps, low_rad: -0.3, high_rad: 0.9}\n"),
                  "reference.low_rad/high_rad: expected a joint angle");
}

TEST(ProblemFileErrors, JointWithMovingPiston) {
  EXPECT_CONTAINS(ErrorOf("problem: muscle-moving\nmodel: {kind: joint}\n"), "model.motion: expected no enabled motion for kind joint");
  EXPECT_NO_THROW(ParseProblemYaml("problem: muscle-moving\nmodel: {kind: joint, motion: {enabled: false}}\n", "t"));
}

TEST(ProblemFileErrors, RangeErrorsFromExplainNameTheFile) {
  // Cross-field rule: the parametric rate must stay positive over the bounds.
  EXPECT_CONTAINS(ErrorOf("model: {params: {c9: -50}}\n"), "bad.yaml: model.params.c7/c8/c9/cg: the rate r(u) must stay > 0");
  EXPECT_CONTAINS(ErrorOf("reference: {kind: levels, times_s: [0, 1], levels_kPa: [200]}\n"),
                  "bad.yaml: reference.times_s/levels_kPa: expected two lists of equal, non-zero length");
  EXPECT_CONTAINS(ErrorOf("problem: chamber-thinplate\nmodel: {thinplate: {gas: {C: 1.5}}}\n"), "bad.yaml: model.thinplate.gas.C must be in (0, 1]");
}

TEST(ProblemFileErrors, ResolveProblemNamesOrFiles) {
  ExpectSameConfig(ShippedProblemConfig("joint-1dof"), ResolveProblem("joint-1dof"));
  EXPECT_EQ(ResolveProblem(kTestData + "joint_steps.yaml").name, "joint_steps");
  try {
    ResolveProblem("chamber-sin");
    FAIL() << "expected a ProblemFileError";
  } catch (const ProblemFileError& e) {
    EXPECT_CONTAINS(e.what(), "chamber-sin: neither a shipped problem");
    EXPECT_CONTAINS(e.what(), "chamber-sine, chamber-steps");
  }
}

// Any edit of a valid file either parses or throws ProblemFileError: never
// another exception, never a crash (seeded mutations of the spec's example).
TEST(ProblemFileErrors, MutatedFilesNeverEscapeAsOtherErrors) {
  std::ifstream in(kTestData + "chamber_spec_example.yaml");
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(good.empty());
  std::mt19937 rng(20240601);
  const std::string alphabet = " :{}[],-#&*!|>'\"\n\t.0123456789eE~abcnx";
  int parsed = 0, rejected = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string text = good;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const size_t at = rng() % text.size();
      switch (rng() % 4) {
        case 0: text[at] = alphabet[rng() % alphabet.size()]; break;
        case 1: text.insert(at, 1, alphabet[rng() % alphabet.size()]); break;
        case 2: text.erase(at, 1 + rng() % 8); break;
        default: text = text.substr(0, at); break;
      }
      if (text.empty()) text = "x";
    }
    try {
      ParseProblemYaml(text, "fuzz.yaml");
      ++parsed;
    } catch (const ProblemFileError& e) {
      ++rejected;
      EXPECT_EQ(std::string(e.what()).rfind("fuzz.yaml", 0), 0u) << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "escaped as " << typeid(e).name() << ": " << e.what() << "\n" << text;
    }
  }
  EXPECT_GT(rejected, 100);
  EXPECT_GT(parsed, 10);  // many edits (comments, whitespace) leave a valid file
}

// ---- the shipped example files ------------------------------------------------------

TEST(ProblemFileExamples, ValidFilesLoadAndBuild) {
  const std::vector<std::string> valid = {"chamber_spec_example.yaml", "parametric_levels.yaml", "thinplate_cvodes.yaml",
                                          "muscle_moving_random.yaml", "joint_steps.yaml", "hand_small.yaml"};
  for (const auto& f : valid) {
    SCOPED_TRACE(f);
    ProblemConfig c;
    ASSERT_NO_THROW(c = LoadProblemFile(kTestData + f));
    EXPECT_EQ(c.Explain(), "");
    Problem p;
    ASSERT_NO_THROW(p = BuildProblem(c));
    EXPECT_EQ(p.Explain(), "");
    // Writing it back reproduces it.
    ExpectSameConfig(c, ParseProblemYaml(ProblemConfigToYaml(c), f));
  }
}

TEST(ProblemFileExamples, ValidFilesCarryTheirValues) {
  const ProblemConfig lv = LoadProblemFile(kTestData + "parametric_levels.yaml");
  EXPECT_EQ(lv.name, "levels-study");
  EXPECT_EQ(lv.parametric.c3, 15.0);  // from params/fit_5cm3.yaml
  EXPECT_EQ(lv.parametric.c9, 3.5);   // model.params wins
  EXPECT_EQ(lv.reference.kind, ReferenceKind::kLevels);
  EXPECT_EQ(lv.reference.times_s, (std::vector<double>{0.0, 0.15, 0.3}));
  EXPECT_EQ(lv.reference.levels, (std::vector<double>{200, 450, 300}));
  EXPECT_EQ(lv.t0, 0.1);
  EXPECT_TRUE(lv.constraints.has_p_max);
  EXPECT_EQ(lv.constraints.du_max, 0.4);
  const Problem p = BuildProblem(lv);
  EXPECT_EQ(p.constraints.size(), 2u);

  const ProblemConfig tp = LoadProblemFile(kTestData + "thinplate_cvodes.yaml");
  EXPECT_EQ(tp.model, ModelKind::kThinPlate);
  EXPECT_EQ(tp.integrator.kind, Integrator::kCvodes);
  EXPECT_EQ(tp.thinplate.valve.k, 2.6);
  EXPECT_EQ(tp.thinplate.gas.T, 296.0);
  EXPECT_EQ(tp.reference.seed, 7u);

  const ProblemConfig mm = LoadProblemFile(kTestData + "muscle_moving_random.yaml");
  EXPECT_TRUE(mm.volume.moving);
  EXPECT_EQ(mm.volume.base_cm3, 2.5);
  EXPECT_EQ(mm.volume.l_mid_mm, 18.75);  // from muscle-moving
  EXPECT_EQ(mm.integrator.substeps, 12);

  const ProblemConfig js = LoadProblemFile(kTestData + "joint_steps.yaml");
  EXPECT_EQ(js.model, ModelKind::kJoint);
  EXPECT_EQ(js.joint_substeps, 6);
  EXPECT_EQ(js.reference.low, -0.3);
  EXPECT_EQ(js.x0_th, 0.05);

  const ProblemConfig hs = LoadProblemFile(kTestData + "hand_small.yaml");
  EXPECT_TRUE(hs.hand);
  EXPECT_EQ(hs.hand_config.n_act, 6);
  EXPECT_EQ(hs.hand_config.seed, 123u);
  EXPECT_EQ(BuildProblem(hs).blocks.size(), 6u);
}

TEST(ProblemFileExamples, InvalidFilesAreRejectedWithTheirKey) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"invalid_unknown_key.yaml", "horizon.dtt: unknown key"},
      {"invalid_dt.yaml", "horizon.dt: expected a number > 0 (s), got -1 (line 4)"},
      {"invalid_malformed.yaml", "malformed YAML at line"},
      {"invalid_joint_kpa.yaml", "reference.offset_kPa: the joint model"},
      {"invalid_missing_params_file.yaml", "model.params_file: cannot read"},
      {"invalid_pc_below_pr.yaml", "supply.pc_kPa: expected > supply.pr_kPa"},
  };
  for (const auto& [file, expect] : cases) {
    SCOPED_TRACE(file);
    const std::string msg = LoadErrorOf(kTestData + file);
    EXPECT_CONTAINS(msg, kTestData + file + ": ");
    EXPECT_CONTAINS(msg, expect);
  }
}

}  // namespace
}  // namespace pneuma

namespace pneuma {
namespace {

// docs/problem-file-keys.md is generated from the loader's key table: a key
// added, removed or re-ranged in the loader fails here until the page is
// regenerated (PNEUMA_UPDATE_DOCS=1 build/tests/test_problems --gtest_filter='*KeyReference*').
TEST(ProblemFileKeyReference, CommittedPageMatchesTheLoadersTable) {
  const std::string generated = ProblemFileKeysMarkdown();
  const fs::path page = fs::path(PNEUMA_SOURCE_DIR) / "docs" / "problem-file-keys.md";
  if (const char* update = std::getenv("PNEUMA_UPDATE_DOCS"); update && std::string(update) == "1")
    std::ofstream(page) << generated;
  std::ifstream in(page);
  const std::string committed((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(committed, generated) << page << " is stale: regenerate it with PNEUMA_UPDATE_DOCS=1 "
                                  << "build/tests/test_problems --gtest_filter='*KeyReference*'";
}

// The page lists what the loader takes: every top-level key it names is accepted,
// and a key it does not name is refused.
TEST(ProblemFileKeyReference, PageKeysAreTheAcceptedKeys) {
  const std::string md = ProblemFileKeysMarkdown();
  for (const char* key : {"`horizon.N`", "`model.thinplate.gas.kappa`", "`reference.levels_rad`", "`hand.seed`"})
    EXPECT_CONTAINS(md, key);
  EXPECT_CONTAINS(md, "| `horizon.N` | integer |  | 1 .. 1000000 | `100` |");
  EXPECT_CONTAINS(md, "| `horizon.dt` | number | s | > 0 | `0.005` |");
  EXPECT_EQ(md.find("`horizon.M`"), std::string::npos);
  EXPECT_CONTAINS(ErrorOf("horizon: {dtt: 3}\n"), "horizon.dtt: unknown key; did you mean 'dt'? valid keys at horizon: N, dt, t0");
}

}  // namespace
}  // namespace pneuma
