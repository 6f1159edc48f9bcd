// YAML problem files (spec problems.md section 5).
//
// ---------------------------------------------------------------------------
// Problem file reference
//
// A problem file is one YAML mapping. `problem:` names the shipped problem to
// start from (default chamber-sine); every other key overrides one value of it,
// so a file only lists what differs. Units are in the key name or below.
//
//   problem: chamber-sine   # chamber-sine | chamber-steps | chamber-random |
//                           # chamber-thinplate | muscle-moving | joint-1dof | hand-40
//   name: my-study          # label in results (default: the file's stem; for
//                           # text parsed without a file, the base problem's name)
//   description: "..."      # one line (default: the base's, noting the file)
//   model:
//     kind: parametric      # parametric | thinplate | joint
//     params: {c2, c3, c4, c5, c6, c7, c8, c9, cg}   # parametric constants
//                           # (pneumatics.md section 5; used by parametric and joint)
//     params_file: fit.yaml # the same keys from another file, flat or nested
//                           # under `params:`; a relative path resolves against
//                           # the problem file's directory. model.params keys
//                           # override the params file.
//     volume_cm3: 5.0       # fixed chamber volume [cm^3] (> 0)
//     integrator: rk4       # thin-plate step: rk4 | cvodes
//     substeps: 10          # RK4 substeps per step (thin-plate; for kind joint
//                           # the joint's RK4 substeps), integer >= 1
//     rtol: 1.0e-8          # CVODES relative tolerance (> 0)
//     atol: 1.0e-2          # CVODES absolute tolerance [Pa] (> 0)
//     thinplate:            # thin-plate model (pneumatics.md sections 1-4), SI
//       a_seal: 0           # seal leak area [m^2] (>= 0)
//       delta: 0.005        # regularized flow band [-]
//       valve: {a_max, a_leak, b, k, u0}      # [m^2], [m^2], [-], [1/V], [V]
//       gas: {kappa, R, M, T, C, Z}           # [-], [J/(mol K)], [kg/mol], [K], [-], [-]
//     joint: {area, r_p, l_mid, v_dead, inertia, b_j, k_j, th_max}
//                           # pneumatics.md section 8, SI: [m^2], [m], [m], [m^3],
//                           # [kg m^2], [N m s/rad], [N m/rad], [rad]
//     motion:               # a moving piston (muscle-moving): v = base + area*l,
//                           # l = l_mid + l_amp sin(2 pi f t); presence turns it on
//       enabled: true       # false: a fixed volume (keeps the values below)
//       base_cm3: 3.0       # [cm^3]
//       area_m2: 6.8e-5     # [m^2]
//       l_mid_mm: 18.75     # [mm]
//       l_amp_mm: 15.0      # [mm]
//       freq_hz: 0.5        # [Hz]
//   supply: {pc_kPa: 620, pr_kPa: 101.325}        # absolute [kPa], pc > pr
//   horizon: {N: 100, dt: 0.005, t0: 0.0}         # N integer in [1, 1000000] (hand:
//                           # N * hand.n_act <= 2000000), dt [s] > 0, t0 [s]
//   x0: {p_kPa: 101.325, w: 0.0, th: 0.0, th_dot: 0.0}
//                           # pressure [kPa] (joint: both chambers), valve memory
//                           # [V], joint angle [rad] and rate [rad/s]
//   reference:
//     kind: sine            # sine | steps | random | levels | jump
//     offset_kPa: 350       # sine, jump
//     amplitude_kPa: 150    # sine, jump
//     freq_hz: 2.0          # sine, jump
//     phase_rad: 0.0        # sine
//     low_kPa: 150          # steps, random, jump
//     high_kPa: 550         # steps, random, jump
//     hold_s: 0.25          # steps, random
//     cutoff_hz: 3.0        # random
//     seed: 1               # steps, random, jump (integer >= 0)
//     mean_interval_s: 1.0  # jump
//     times_s: [0, 0.5]     # levels: ascending, the first 0
//     levels_kPa: [200, 400]  # levels: same length as times_s
//     # The joint tracks its angle: it takes offset_rad, amplitude_rad, low_rad,
//     # high_rad and levels_rad instead of the _kPa keys (and the _kPa keys are
//     # an error there, as the _rad keys are for the chamber models); its
//     # reference must stay within +-model.joint.th_max.
//   cost:
//     alpha_p: 1.0          # pressure tracking weight (pressure in MPa)
//     alpha_u: 1.0e-4       # command effort weight
//     alpha_w: 1.0e-4       # command change (u - w) weight
//     penalty: quadratic    # quadratic | smooth_abs
//     eps_p: 1.0e-3         # smooth_abs width for pressure [MPa] (joint: angle [rad])
//     eps_u: 1.0e-2         # smooth_abs width for commands [V]
//     udes: 0.0             # desired command [V]
//     alpha_th: 10.0        # joint angle tracking weight
//     alpha_cc: 1.0e-3      # joint co-contraction weight
//   bounds: {u_min: -2.0, u_max: 2.0}             # [V], u_min < u_max
//   constraints:            # each key present adds the constraint
//     p_max_kPa: 500        # pressure ceiling [kPa] (> 0)
//     du_max: 0.5           # |u_k - w_k| <= du_max [V] (> 0)
//   hand: {n_act: 40, seed: 40}   # only with problem: hand-40; n_act 1..64
//
// Rules:
// - Every key above is accepted whatever the model kind (a file may carry the
//   thin-plate values of a parametric study); the exceptions are the unit-
//   specific reference keys, `hand` (needs problem: hand-40), and, for hand-40,
//   `reference`, `model.volume_cm3` and `model.motion`, which hand-40 replaces
//   by per-actuator values (seeded by hand.seed). kind joint cannot be combined
//   with hand-40 or with an enabled motion (the joint derives its volumes).
// - Changing model.kind across joint / chamber replaces the base's reference
//   by that of joint-1dof (resp. chamber-sine) before the file's reference
//   keys apply, so an inherited reference is never read in the wrong unit.
// - Strict: unknown or duplicate keys, wrong types (a quoted string or a
//   mapping where a number is expected, a non-integer for N, substeps, seed,
//   n_act), NaN/infinity, out-of-range values, unknown enum strings and
//   malformed YAML, and numbers of magnitude above 1e12 (no physical value
//   in these units comes near; larger ones overflow when sampled) are
//   errors (ProblemFileError naming the file, the dotted
//   key, the expectation and what was found, with the line where known).
// - After mapping, ProblemConfig::Explain() checks the cross-field rules
//   (pc > pr, u_min < u_max, the parametric rate stays > 0 over the bounds...).
// ---------------------------------------------------------------------------
#include "pneuma/problems/problem_file.h"

#include <fmt/format.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "pneuma/common/yaml_reader.h"
#include "pneuma/problems/registry.h"

namespace pneuma {
namespace {

namespace fs = std::filesystem;

constexpr const char* kDefaultBase = "chamber-sine";
constexpr int kMaxHorizon = 1000000;   // N above this is a typo, not a study
// A hand's memory grows with N * n_act (samples per node and actuator, in
// each block and in the stacked view): this keeps the largest near 200 MB,
// where N = 1000000 with 64 actuators would need gigabytes.
constexpr std::int64_t kMaxHandNodes = 2000000;
constexpr int kMaxSubsteps = 100000;
// Numbers above yaml::kMaxNumberMagnitude are refused by the reader: beyond
// it the SI conversions, sums and products that sample the references and
// inputs (t0 + k*dt, kPa -> Pa, area * length) could overflow to inf
// (tests/fuzz/corpus/problem_yaml/regress_inf_*).
constexpr std::uintmax_t kMaxFileBytes = yaml::kMaxFileBytes;

// ---- error context ---------------------------------------------------------

using yaml::Bound;
using yaml::EnumName;
using yaml::EnumTable;
using yaml::Found;
using yaml::MapReader;

struct Ctx {
  yaml::Source src;  ///< names the file in messages (and the note appended to each)
  fs::path dir;      ///< where relative paths in the file resolve
};

[[noreturn]] void Fail(const Ctx& c, const std::string& key, const std::string& msg,
                       const YAML::Mark& mark = YAML::Mark::null_mark()) {
  yaml::Fail(c.src, key, msg, mark);
}

std::string ShippedNames() {
  std::vector<std::string> names;
  for (const auto& p : ShippedProblems()) names.push_back(p.name);
  return yaml::Join(names);
}

std::string Shorten(std::string s) {
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  for (char& ch : s)
    if (static_cast<unsigned char>(ch) < 0x20) ch = ' ';
  return s;
}

bool ReadTextFile(const fs::path& path, std::string& text, std::string& why) {
  return yaml::ReadTextFile(path, text, why, "a problem file is a few kB", kMaxFileBytes);
}

const EnumTable<ModelKind> kModelKinds = {
    {"parametric", ModelKind::kParametric}, {"thinplate", ModelKind::kThinPlate}, {"joint", ModelKind::kJoint}};
const EnumTable<ReferenceKind> kReferenceKinds = {{"sine", ReferenceKind::kSine},
                                                  {"steps", ReferenceKind::kSteps},
                                                  {"random", ReferenceKind::kRandom},
                                                  {"levels", ReferenceKind::kLevels},
                                                  {"jump", ReferenceKind::kJump}};
const EnumTable<Penalty> kPenalties = {{"quadratic", Penalty::kQuadratic}, {"smooth_abs", Penalty::kSmoothAbs}};
const EnumTable<Integrator> kIntegrators = {{"rk4", Integrator::kRk4}, {"cvodes", Integrator::kCvodes}};

// ---- sections ----------------------------------------------------------------------

const std::vector<std::string> kParamKeys = {"c2", "c3", "c4", "c5", "c6", "c7", "c8", "c9", "cg"};

void ReadParams(const MapReader& r, ParametricParams& p) {
  r.Number("c2", p.c2, Bound::kAny, "V");
  r.Number("c3", p.c3, Bound::kNonNegative, "1/V");
  r.Number("c4", p.c4, Bound::kNonNegative, "1/V^3");
  r.Number("c5", p.c5, Bound::kAny, "1/cm^3");
  r.Number("c6", p.c6, Bound::kNonNegative, "1/cm^3");
  r.Number("c7", p.c7, Bound::kAny, "1/(s V)");
  r.Number("c8", p.c8, Bound::kAny, "-");
  r.Number("c9", p.c9, Bound::kAny, "1/s");
  r.Number("cg", p.cg, Bound::kPositive, "V");
}

void ReadParamsFile(const MapReader& model, const Ctx& ctx, ParametricParams& p) {
  std::string name;
  model.String("params_file", name, "a file name");
  if (name.empty()) model.FailAt("params_file", "expected a file name, got an empty string");
  fs::path path(name);
  if (path.is_relative() && !ctx.dir.empty()) path = ctx.dir / path;
  std::string text, why;
  if (!ReadTextFile(path, text, why)) model.FailAt("params_file", fmt::format("cannot read '{}': {}", path.string(), why));
  const Ctx pctx{{path.string(), fmt::format(" [params file named by {}: {}]", ctx.src.origin, model.Key("params_file"))},
                 path.parent_path()};
  const YAML::Node doc = yaml::LoadDocument(pctx.src, text, "parametric constants");
  if (doc.size() == 1 && doc.begin()->first.IsScalar() && doc.begin()->first.Scalar() == "params") {
    const MapReader top(pctx.src, "", doc, YAML::Mark::null_mark(), {"params"});
    ReadParams(*top.Sub("params", kParamKeys), p);
  } else {
    std::vector<std::string> keys = kParamKeys;
    keys.push_back("params");
    const MapReader flat(pctx.src, "", doc, YAML::Mark::null_mark(), keys);
    if (flat.Has("params"))
      flat.FailAt("params", "expected either the constants at the top level or all of them under params:, not both");
    ReadParams(flat, p);
  }
}

void ReadModel(const MapReader& top, const Ctx& ctx, ProblemConfig& c) {
  const auto m = top.Sub("model", {"kind", "params", "params_file", "volume_cm3", "integrator", "substeps", "rtol",
                                   "atol", "thinplate", "joint", "motion"});
  if (!m) return;
  ModelKind kind = c.model;
  if (m->Enum("kind", kind, kModelKinds)) {
    if (kind == ModelKind::kJoint && c.hand)
      m->FailAt("kind", "expected parametric or thinplate for hand-40 (its actuators are independent chambers), got joint");
    const bool was_joint = c.model == ModelKind::kJoint, is_joint = kind == ModelKind::kJoint;
    if (was_joint != is_joint) c.reference = ShippedProblemConfig(is_joint ? "joint-1dof" : "chamber-sine").reference;
    c.model = kind;
  }
  if (m->Has("params_file")) ReadParamsFile(*m, ctx, c.parametric);
  if (auto p = m->Sub("params", kParamKeys)) ReadParams(*p, c.parametric);
  if (m->Has("volume_cm3") && c.hand)
    m->FailAt("volume_cm3", "not used by hand-40: each actuator has its own volume (drawn from hand.seed)");
  m->Number("volume_cm3", c.volume.volume_cm3, Bound::kPositive, "cm^3");
  m->Enum("integrator", c.integrator.kind, kIntegrators);
  m->Integer("substeps", c.model == ModelKind::kJoint ? c.joint_substeps : c.integrator.substeps, 1, kMaxSubsteps);
  m->Number("rtol", c.integrator.rtol, Bound::kPositive, "-");
  m->Number("atol", c.integrator.atol, Bound::kPositive, "Pa");
  if (auto tp = m->Sub("thinplate", {"a_seal", "delta", "valve", "gas"})) {
    ThinPlateParams& t = c.thinplate;
    tp->Number("a_seal", t.a_seal, Bound::kNonNegative, "m^2");
    tp->Number("delta", t.delta, Bound::kPositive, "-");
    if (auto v = tp->Sub("valve", {"a_max", "a_leak", "b", "k", "u0"})) {
      v->Number("a_max", t.valve.a_max, Bound::kPositive, "m^2");
      v->Number("a_leak", t.valve.a_leak, Bound::kPositive, "m^2");
      v->Number("b", t.valve.b, Bound::kPositive, "-");
      v->Number("k", t.valve.k, Bound::kPositive, "1/V");
      v->Number("u0", t.valve.u0, Bound::kAny, "V");
    }
    if (auto g = tp->Sub("gas", {"kappa", "R", "M", "T", "C", "Z"})) {
      g->Number("kappa", t.gas.kappa, Bound::kPositive, "-");
      g->Number("R", t.gas.R, Bound::kPositive, "J/(mol K)");
      g->Number("M", t.gas.M, Bound::kPositive, "kg/mol");
      g->Number("T", t.gas.T, Bound::kPositive, "K");
      g->Number("C", t.gas.C, Bound::kPositive, "-");
      g->Number("Z", t.gas.Z, Bound::kPositive, "-");
    }
  }
  if (auto j = m->Sub("joint", {"area", "r_p", "l_mid", "v_dead", "inertia", "b_j", "k_j", "th_max"})) {
    JointParams& p = c.joint;
    j->Number("area", p.area, Bound::kPositive, "m^2");
    j->Number("r_p", p.r_p, Bound::kPositive, "m");
    j->Number("l_mid", p.l_mid, Bound::kPositive, "m");
    j->Number("v_dead", p.v_dead, Bound::kPositive, "m^3");
    j->Number("inertia", p.inertia, Bound::kPositive, "kg m^2");
    j->Number("b_j", p.b_j, Bound::kNonNegative, "N m s/rad");
    j->Number("k_j", p.k_j, Bound::kNonNegative, "N m/rad");
    j->Number("th_max", p.th_max, Bound::kPositive, "rad");
  }
  if (m->Has("motion") && c.hand)
    m->FailAt("motion", "not used by hand-40: each actuator's volume is held over the horizon (drawn from hand.seed)");
  if (auto mo = m->Sub("motion", {"enabled", "base_cm3", "area_m2", "l_mid_mm", "l_amp_mm", "freq_hz"})) {
    VolumeConfig& v = c.volume;
    v.moving = true;
    mo->Bool("enabled", v.moving);
    mo->Number("base_cm3", v.base_cm3, Bound::kPositive, "cm^3");
    mo->Number("area_m2", v.area_m2, Bound::kPositive, "m^2");
    mo->Number("l_mid_mm", v.l_mid_mm, Bound::kNonNegative, "mm");
    mo->Number("l_amp_mm", v.l_amp_mm, Bound::kAny, "mm");
    mo->Number("freq_hz", v.freq_hz, Bound::kNonNegative, "Hz");
  }
}

void ReadReference(const MapReader& top, const std::string& base, ProblemConfig& c) {
  if (top.Has("reference") && c.hand)
    top.FailAt("reference", "not used by hand-40: each actuator draws its own sine or random reference from hand.seed");
  const auto r = top.Sub("reference", {"kind", "offset_kPa", "amplitude_kPa", "offset_rad", "amplitude_rad",
                                       "freq_hz", "phase_rad", "low_kPa", "high_kPa", "low_rad", "high_rad", "hold_s",
                                       "cutoff_hz", "seed", "times_s", "levels_kPa", "levels_rad", "mean_interval_s"});
  if (!r) return;
  const bool joint = c.model == ModelKind::kJoint;
  const char* unit = joint ? "rad" : "kPa";
  for (const char* stem : {"offset", "amplitude", "low", "high", "levels"}) {
    const std::string wrong = fmt::format("{}_{}", stem, joint ? "kPa" : "rad");
    if (r->Has(wrong))
      r->FailAt(wrong, joint ? fmt::format("the joint model ({}) tracks the angle th: use reference.{}_rad", base, stem)
                             : fmt::format("this chamber model tracks the pressure p: use reference.{}_kPa", stem));
  }
  ReferenceConfig& ref = c.reference;
  const auto key = [&](const char* stem) { return fmt::format("{}_{}", stem, unit); };
  r->Enum("kind", ref.kind, kReferenceKinds);
  r->Number(key("offset"), ref.offset, Bound::kAny, unit);
  r->Number(key("amplitude"), ref.amplitude, Bound::kAny, unit);
  r->Number("freq_hz", ref.freq_hz, Bound::kNonNegative, "Hz");
  r->Number("phase_rad", ref.phase_rad, Bound::kAny, "rad");
  r->Number(key("low"), ref.low, Bound::kAny, unit);
  r->Number(key("high"), ref.high, Bound::kAny, unit);
  r->Number("hold_s", ref.hold_s, Bound::kPositive, "s");
  r->Number("cutoff_hz", ref.cutoff_hz, Bound::kPositive, "Hz");
  r->Seed("seed", ref.seed);
  r->Numbers("times_s", ref.times_s, "s");
  r->Numbers(key("levels"), ref.levels, unit);
  r->Number("mean_interval_s", ref.mean_interval_s, Bound::kPositive, "s");
}

void ReadRest(const MapReader& top, ProblemConfig& c) {
  if (auto s = top.Sub("supply", {"pc_kPa", "pr_kPa"})) {
    s->Number("pc_kPa", c.pc_kPa, Bound::kPositive, "kPa, absolute");
    s->Number("pr_kPa", c.pr_kPa, Bound::kPositive, "kPa, absolute");
  }
  if (auto h = top.Sub("horizon", {"N", "dt", "t0"})) {
    h->Integer("N", c.N, 1, kMaxHorizon);
    h->Number("dt", c.dt, Bound::kPositive, "s");
    h->Number("t0", c.t0, Bound::kAny, "s");
  }
  if (auto x = top.Sub("x0", {"p_kPa", "w", "th", "th_dot"})) {
    x->Number("p_kPa", c.x0_p_kPa, Bound::kPositive, "kPa, absolute");
    x->Number("w", c.x0_w, Bound::kAny, "V");
    x->Number("th", c.x0_th, Bound::kAny, "rad");
    x->Number("th_dot", c.x0_th_dot, Bound::kAny, "rad/s");
  }
  if (auto k = top.Sub("cost", {"alpha_p", "alpha_u", "alpha_w", "penalty", "eps_p", "eps_u", "udes", "alpha_th",
                                "alpha_cc"})) {
    TrackingWeights& w = c.cost;
    k->Number("alpha_p", w.alpha_p, Bound::kNonNegative, "1/MPa^2");
    k->Number("alpha_u", w.alpha_u, Bound::kNonNegative, "1/V^2");
    k->Number("alpha_w", w.alpha_w, Bound::kNonNegative, "1/V^2");
    k->Enum("penalty", w.penalty, kPenalties);
    k->Number("eps_p", w.eps_p, Bound::kPositive, "MPa");
    k->Number("eps_u", w.eps_u, Bound::kPositive, "V");
    k->Number("udes", w.udes, Bound::kAny, "V");
    k->Number("alpha_th", w.alpha_th, Bound::kNonNegative, "1/rad^2");
    k->Number("alpha_cc", w.alpha_cc, Bound::kNonNegative, "1/MPa");
  }
  if (auto b = top.Sub("bounds", {"u_min", "u_max"})) {
    b->Number("u_min", c.u_min, Bound::kAny, "V");
    b->Number("u_max", c.u_max, Bound::kAny, "V");
  }
  if (auto k = top.Sub("constraints", {"p_max_kPa", "du_max"})) {
    if (k->Number("p_max_kPa", c.constraints.p_max_kPa, Bound::kPositive, "kPa, absolute")) c.constraints.has_p_max = true;
    if (k->Number("du_max", c.constraints.du_max, Bound::kPositive, "V")) c.constraints.has_du_max = true;
  }
}

// Rules that tie keys together and that ProblemConfig::Explain does not cover.
void CheckStructure(const MapReader& top, const Ctx& ctx, const std::string& base, ProblemConfig& c) {
  if (c.hand && static_cast<std::int64_t>(c.N) * c.hand_config.n_act > kMaxHandNodes) {
    const auto h = top.Find("horizon");
    Fail(ctx, "horizon.N",
         fmt::format("expected N * hand.n_act <= {} for a hand problem (memory grows with both), got {} * {}",
                     kMaxHandNodes, c.N, c.hand_config.n_act),
         h ? h->mark : YAML::Mark::null_mark());
  }
  if (c.model == ModelKind::kJoint && c.volume.moving) {
    const auto m = top.Find("model");
    Fail(ctx, "model.motion",
         fmt::format("expected no enabled motion for kind joint (the joint derives its chamber volumes from the "
                     "angle); the base problem {} moves its piston unless model.motion.enabled is false",
                     base),
         m ? m->mark : YAML::Mark::null_mark());
  }
  if (c.model == ModelKind::kJoint) {
    const ReferenceConfig& r = c.reference;
    const double lim = c.joint.th_max * (1 + 1e-12);
    const std::string hint = fmt::format(" (values the file does not set come from the base problem {})", base);
    const auto fail = [&](const std::string& key, const std::string& got) {
      const auto e = top.Find("reference");
      Fail(ctx, key,
           fmt::format("expected a joint angle reference within +-model.joint.th_max = {} rad, got {}{}", c.joint.th_max,
                       got, hint),
           e ? e->mark : YAML::Mark::null_mark());
    };
    switch (r.kind) {
      case ReferenceKind::kSine:
        if (!(std::abs(r.offset) + std::abs(r.amplitude) <= lim))
          fail("reference.offset_rad/amplitude_rad", fmt::format("offset {} and amplitude {}", r.offset, r.amplitude));
        break;
      case ReferenceKind::kSteps:
      case ReferenceKind::kRandom:
      case ReferenceKind::kJump:
        if (!(std::abs(r.low) <= lim && std::abs(r.high) <= lim))
          fail("reference.low_rad/high_rad", fmt::format("low {} and high {}", r.low, r.high));
        break;
      case ReferenceKind::kLevels:
        for (size_t i = 0; i < r.levels.size(); ++i)
          if (!(std::abs(r.levels[i]) <= lim)) fail(fmt::format("reference.levels_rad[{}]", i), fmt::format("{}", r.levels[i]));
        break;
    }
  }
}

ProblemConfig Parse(const std::string& text, const Ctx& ctx, const std::string& default_name,
                    const std::string& description_note) {
  const YAML::Node doc = yaml::LoadDocument(ctx.src, text, "problem keys (problem, model, horizon, ...)");
  const MapReader top(ctx.src, "", doc, YAML::Mark::null_mark(),
                      {"problem", "name", "description", "model", "supply", "horizon", "x0", "reference", "cost",
                       "bounds", "constraints", "hand"});
  std::string base = kDefaultBase;
  if (top.String("problem", base, "a shipped problem name") && !IsShippedProblem(base))
    top.FailAt("problem", fmt::format("unknown problem '{}'; shipped problems: {}", Shorten(base), ShippedNames()));
  ProblemConfig c = ShippedProblemConfig(base);
  c.name = default_name.empty() ? base : default_name;
  if (!description_note.empty()) c.description += description_note;
  top.String("name", c.name);
  top.String("description", c.description);
  ReadModel(top, ctx, c);
  ReadReference(top, base, c);
  ReadRest(top, c);
  if (auto h = top.Sub("hand", {"n_act", "seed"})) {
    if (!c.hand) top.FailAt("hand", fmt::format("only valid with problem: hand-40 (the base here is {})", base));
    h->Integer("n_act", c.hand_config.n_act, 1, 64);
    h->Seed("seed", c.hand_config.seed);
  }
  CheckStructure(top, ctx, base, c);
  if (const std::string why = c.Explain(); !why.empty())
    throw ProblemFileError(fmt::format("{}: {}{}", ctx.src.origin, why, ctx.src.note));
  return c;
}

/// Parse with every foreign exception turned into a ProblemFileError.
ProblemConfig ParseGuarded(const std::string& text, const Ctx& ctx, const std::string& default_name,
                           const std::string& description_note) {
  try {
    return Parse(text, ctx, default_name, description_note);
  } catch (const ProblemFileError&) {
    throw;
  } catch (const yaml::YamlError& e) {  // already names the file
    throw ProblemFileError(e.what());
  } catch (const YAML::Exception& e) {
    throw ProblemFileError(fmt::format("{}: invalid YAML: {}", ctx.src.origin, e.what()));
  } catch (const std::exception& e) {
    throw ProblemFileError(fmt::format("{}: {}", ctx.src.origin, e.what()));
  }
}

// ---- writing -----------------------------------------------------------------------

std::string Num(double v) {
  if (std::isnan(v)) return ".nan";
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  return fmt::format("{}", v);
}

std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (u < 0x20 || u == 0x7f) {
      out += fmt::format("\\x{:02x}", u);
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

std::string NumList(const std::vector<double>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + Num(v[i]);
  return s + "]";
}

}  // namespace

ProblemConfig ParseProblemYaml(const std::string& text, const std::string& origin, const std::string& base_dir) {
  return ParseGuarded(text, Ctx{{origin, ""}, fs::path(base_dir)}, "", "");
}

ProblemConfig ParseProblemYaml(const std::string& text, const std::string& origin) {
  return ParseProblemYaml(text, origin, "");
}

ProblemConfig LoadProblemFile(const std::string& path) {
  std::string text, why;
  if (!ReadTextFile(path, text, why)) throw ProblemFileError(fmt::format("{}: cannot read the problem file: {}", path, why));
  const fs::path p(path);
  return ParseGuarded(text, Ctx{{path, ""}, p.parent_path()}, p.stem().string(),
                      fmt::format(" (overrides from {})", p.filename().string()));
}

ProblemConfig ResolveProblem(const std::string& name_or_file) {
  if (IsShippedProblem(name_or_file)) return ShippedProblemConfig(name_or_file);
  std::error_code ec;
  if (!fs::exists(fs::path(name_or_file), ec))
    throw ProblemFileError(fmt::format("{}: neither a shipped problem ({}) nor an existing problem file",
                                       name_or_file, ShippedNames()));
  return LoadProblemFile(name_or_file);
}

std::string ProblemConfigToYaml(const ProblemConfig& c) {
  std::string base;
  if (IsShippedProblem(c.name) && ShippedProblemConfig(c.name).hand == c.hand) {
    base = c.name;
  } else {
    base = c.hand ? "hand-40" : c.model == ModelKind::kJoint ? "joint-1dof" : kDefaultBase;
  }
  const bool joint = c.model == ModelKind::kJoint;
  const char* unit = joint ? "rad" : "kPa";
  const ParametricParams& pp = c.parametric;
  const ThinPlateParams& tp = c.thinplate;
  const JointParams& jp = c.joint;
  const VolumeConfig& v = c.volume;
  const ReferenceConfig& r = c.reference;
  const TrackingWeights& w = c.cost;

  std::string y;
  y += "# Pneuma problem file (spec problems.md section 5), written by ProblemConfigToYaml:\n";
  y += "# every key is spelled out so that the study can be repeated exactly.\n";
  y += fmt::format("problem: {}\n", base);
  y += fmt::format("name: {}\n", Quote(c.name));
  y += fmt::format("description: {}\n", Quote(c.description));
  y += "model:\n";
  y += fmt::format("  kind: {}\n", EnumName(kModelKinds, c.model));
  y += fmt::format("  params: {{c2: {}, c3: {}, c4: {}, c5: {}, c6: {}, c7: {}, c8: {}, c9: {}, cg: {}}}\n", Num(pp.c2),
                   Num(pp.c3), Num(pp.c4), Num(pp.c5), Num(pp.c6), Num(pp.c7), Num(pp.c8), Num(pp.c9), Num(pp.cg));
  if (!c.hand) {
    y += fmt::format("  volume_cm3: {}\n", Num(v.volume_cm3));
    y += fmt::format(
        "  motion: {{enabled: {}, base_cm3: {}, area_m2: {}, l_mid_mm: {}, l_amp_mm: {}, freq_hz: {}}}\n",
        v.moving ? "true" : "false", Num(v.base_cm3), Num(v.area_m2), Num(v.l_mid_mm), Num(v.l_amp_mm),
        Num(v.freq_hz));
  }
  y += fmt::format("  integrator: {}\n", EnumName(kIntegrators, c.integrator.kind));
  y += fmt::format("  substeps: {}\n", joint ? c.joint_substeps : c.integrator.substeps);
  y += fmt::format("  rtol: {}\n", Num(c.integrator.rtol));
  y += fmt::format("  atol: {}\n", Num(c.integrator.atol));
  y += "  thinplate:\n";
  y += fmt::format("    a_seal: {}\n", Num(tp.a_seal));
  y += fmt::format("    delta: {}\n", Num(tp.delta));
  y += fmt::format("    valve: {{a_max: {}, a_leak: {}, b: {}, k: {}, u0: {}}}\n", Num(tp.valve.a_max),
                   Num(tp.valve.a_leak), Num(tp.valve.b), Num(tp.valve.k), Num(tp.valve.u0));
  y += fmt::format("    gas: {{kappa: {}, R: {}, M: {}, T: {}, C: {}, Z: {}}}\n", Num(tp.gas.kappa), Num(tp.gas.R),
                   Num(tp.gas.M), Num(tp.gas.T), Num(tp.gas.C), Num(tp.gas.Z));
  y += fmt::format(
      "  joint: {{area: {}, r_p: {}, l_mid: {}, v_dead: {}, inertia: {}, b_j: {}, k_j: {}, th_max: {}}}\n",
      Num(jp.area), Num(jp.r_p), Num(jp.l_mid), Num(jp.v_dead), Num(jp.inertia), Num(jp.b_j), Num(jp.k_j),
      Num(jp.th_max));
  y += fmt::format("supply: {{pc_kPa: {}, pr_kPa: {}}}\n", Num(c.pc_kPa), Num(c.pr_kPa));
  y += fmt::format("horizon: {{N: {}, dt: {}, t0: {}}}\n", c.N, Num(c.dt), Num(c.t0));
  y += fmt::format("x0: {{p_kPa: {}, w: {}, th: {}, th_dot: {}}}\n", Num(c.x0_p_kPa), Num(c.x0_w), Num(c.x0_th),
                   Num(c.x0_th_dot));
  if (!c.hand) {
    y += "reference:\n";
    y += fmt::format("  kind: {}\n", EnumName(kReferenceKinds, r.kind));
    y += fmt::format("  offset_{}: {}\n", unit, Num(r.offset));
    y += fmt::format("  amplitude_{}: {}\n", unit, Num(r.amplitude));
    y += fmt::format("  freq_hz: {}\n", Num(r.freq_hz));
    y += fmt::format("  phase_rad: {}\n", Num(r.phase_rad));
    y += fmt::format("  low_{}: {}\n", unit, Num(r.low));
    y += fmt::format("  high_{}: {}\n", unit, Num(r.high));
    y += fmt::format("  hold_s: {}\n", Num(r.hold_s));
    y += fmt::format("  cutoff_hz: {}\n", Num(r.cutoff_hz));
    y += fmt::format("  seed: {}\n", r.seed);
    y += fmt::format("  mean_interval_s: {}\n", Num(r.mean_interval_s));
    y += fmt::format("  times_s: {}\n", NumList(r.times_s));
    y += fmt::format("  levels_{}: {}\n", unit, NumList(r.levels));
  }
  y += "cost:\n";
  y += fmt::format("  alpha_p: {}\n", Num(w.alpha_p));
  y += fmt::format("  alpha_u: {}\n", Num(w.alpha_u));
  y += fmt::format("  alpha_w: {}\n", Num(w.alpha_w));
  y += fmt::format("  penalty: {}\n", EnumName(kPenalties, w.penalty));
  y += fmt::format("  eps_p: {}\n", Num(w.eps_p));
  y += fmt::format("  eps_u: {}\n", Num(w.eps_u));
  y += fmt::format("  udes: {}\n", Num(w.udes));
  y += fmt::format("  alpha_th: {}\n", Num(w.alpha_th));
  y += fmt::format("  alpha_cc: {}\n", Num(w.alpha_cc));
  y += fmt::format("bounds: {{u_min: {}, u_max: {}}}\n", Num(c.u_min), Num(c.u_max));
  if (c.constraints.has_p_max || c.constraints.has_du_max) {
    y += "constraints:\n";
    if (c.constraints.has_p_max) y += fmt::format("  p_max_kPa: {}\n", Num(c.constraints.p_max_kPa));
    if (c.constraints.has_du_max) y += fmt::format("  du_max: {}\n", Num(c.constraints.du_max));
  }
  if (c.hand) y += fmt::format("hand: {{n_act: {}, seed: {}}}\n", c.hand_config.n_act, c.hand_config.seed);
  return y;
}

}  // namespace pneuma
