// YAML problem files (docs/problem-files.md).
//
// The accepted keys, with type, unit, range and meaning, are the key table
// below (KeyTable); docs/problem-file-keys.md is generated from it
// (ProblemFileKeysMarkdown, checked by tests/problems/problem_file_test.cc).
// The rules that tie keys together are in kRules, printed on the same page.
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

// ---- the key table -------------------------------------------------------------
//
// Every key a problem file accepts, with its type, unit, range and meaning:
// the readers below take their valid keys, bounds and units from here, and
// docs/problem-file-keys.md is generated from it (ProblemFileKeysMarkdown).

enum class KeyType { kSection, kNumber, kInteger, kSeed, kString, kBool, kEnum, kNumbers };

struct KeySpec {
  const char* key;     ///< dotted
  KeyType type;
  Bound bound;         ///< numbers
  const char* unit;    ///< numbers: the unit in messages and the docs
  std::int64_t lo, hi; ///< integers
  const char* doc;     ///< one line; enums list their words
};

KeySpec Sec(const char* key, const char* doc) { return {key, KeyType::kSection, Bound::kAny, "", 0, 0, doc}; }
KeySpec Num(const char* key, Bound b, const char* unit, const char* doc) { return {key, KeyType::kNumber, b, unit, 0, 0, doc}; }
KeySpec Int(const char* key, std::int64_t lo, std::int64_t hi, const char* doc) {
  return {key, KeyType::kInteger, Bound::kAny, "", lo, hi, doc};
}
KeySpec Of(const char* key, KeyType t, const char* doc) { return {key, t, Bound::kAny, "", 0, 0, doc}; }

const std::vector<KeySpec>& KeyTable() {
  using B = Bound;
  using T = KeyType;
  static const std::vector<KeySpec> table = {
      Of("problem", T::kString, "the shipped problem to start from (every other key overrides one of its values)"),
      Of("name", T::kString, "label in results (default: the file's stem)"),
      Of("description", T::kString, "one line (default: the base's, noting the file)"),
      Sec("model", "the plant model"),
      Of("model.kind", T::kEnum, "parametric | thinplate | joint"),
      Sec("model.params", "parametric constants (docs/physics.md; used by parametric and joint)"),
      Num("model.params.c2", B::kAny, "V", "parametric constant c2"),
      Num("model.params.c3", B::kNonNegative, "1/V", "parametric constant c3"),
      Num("model.params.c4", B::kNonNegative, "1/V^3", "parametric constant c4"),
      Num("model.params.c5", B::kAny, "1/cm^3", "parametric constant c5"),
      Num("model.params.c6", B::kNonNegative, "1/cm^3", "parametric constant c6"),
      Num("model.params.c7", B::kAny, "1/(s V)", "parametric constant c7"),
      Num("model.params.c8", B::kAny, "-", "parametric constant c8"),
      Num("model.params.c9", B::kAny, "1/s", "parametric constant c9"),
      Num("model.params.cg", B::kPositive, "V", "parametric constant cg"),
      Of("model.params_file", T::kString,
         "the same constants from another file, flat or under params: (relative: to the problem file's folder); "
         "model.params overrides it"),
      Num("model.volume_cm3", B::kPositive, "cm^3", "fixed chamber volume"),
      Of("model.integrator", T::kEnum, "thin-plate step: rk4 | cvodes"),
      Int("model.substeps", 1, kMaxRk4Substeps,
          "RK4 substeps per step, or auto (thin-plate only): the fewest inside RK4's stability region at the smallest "
          "volume (for kind joint: the joint's, an integer)"),
      Num("model.rtol", B::kPositive, "-", "CVODES relative tolerance"),
      Num("model.atol", B::kPositive, "Pa", "CVODES absolute tolerance"),
      Sec("model.thinplate", "thin-plate model (docs/physics.md), SI"),
      Num("model.thinplate.a_seal", B::kNonNegative, "m^2", "seal leak area"),
      Num("model.thinplate.delta", B::kPositive, "-", "regularized flow band"),
      Sec("model.thinplate.valve", "valve port areas (Gompertz)"),
      Num("model.thinplate.valve.a_max", B::kPositive, "m^2", "open port area"),
      Num("model.thinplate.valve.a_leak", B::kPositive, "m^2", "closed port area"),
      Num("model.thinplate.valve.b", B::kPositive, "-", "Gompertz displacement"),
      Num("model.thinplate.valve.k", B::kPositive, "1/V", "Gompertz growth"),
      Num("model.thinplate.valve.u0", B::kAny, "V", "port opening offset"),
      Sec("model.thinplate.gas", "gas constants"),
      Num("model.thinplate.gas.kappa", B::kPositive, "-", "ratio of specific heats"),
      Num("model.thinplate.gas.R", B::kPositive, "J/(mol K)", "gas constant"),
      Num("model.thinplate.gas.M", B::kPositive, "kg/mol", "molar mass"),
      Num("model.thinplate.gas.T", B::kPositive, "K", "temperature"),
      Num("model.thinplate.gas.C", B::kPositive, "-", "discharge coefficient"),
      Num("model.thinplate.gas.Z", B::kPositive, "-", "compressibility factor"),
      Sec("model.joint", "antagonistic joint (docs/physics.md), SI"),
      Num("model.joint.area", B::kPositive, "m^2", "piston area"),
      Num("model.joint.r_p", B::kPositive, "m", "pulley radius"),
      Num("model.joint.l_mid", B::kPositive, "m", "chamber length at th = 0"),
      Num("model.joint.v_dead", B::kPositive, "m^3", "dead volume per chamber"),
      Num("model.joint.inertia", B::kPositive, "kg m^2", "inertia"),
      Num("model.joint.b_j", B::kNonNegative, "N m s/rad", "viscous damping"),
      Num("model.joint.k_j", B::kNonNegative, "N m/rad", "spring"),
      Num("model.joint.th_max", B::kPositive, "rad", "end stops at +-th_max"),
      Sec("model.motion", "a moving piston: v = base + area*l, l = l_mid + l_amp sin(2 pi f t); presence turns it on"),
      Of("model.motion.enabled", T::kBool, "false: a fixed volume (keeps the values below)"),
      Num("model.motion.base_cm3", B::kPositive, "cm^3", "volume at l = 0"),
      Num("model.motion.area_m2", B::kPositive, "m^2", "piston area"),
      Num("model.motion.l_mid_mm", B::kNonNegative, "mm", "mean stroke"),
      Num("model.motion.l_amp_mm", B::kAny, "mm", "stroke amplitude"),
      Num("model.motion.freq_hz", B::kNonNegative, "Hz", "stroke frequency"),
      Sec("supply", "pressures, absolute"),
      Num("supply.pc_kPa", B::kPositive, "kPa, absolute", "supply pressure (> pr)"),
      Num("supply.pr_kPa", B::kPositive, "kPa, absolute", "room pressure"),
      Sec("horizon", "the discretization"),
      Int("horizon.N", 1, kMaxHorizon, "intervals (hand: N * hand.n_act <= 2000000)"),
      Num("horizon.dt", B::kPositive, "s", "interval length"),
      Num("horizon.t0", B::kAny, "s", "start time"),
      Sec("x0", "the initial state"),
      Num("x0.p_kPa", B::kPositive, "kPa, absolute", "pressure (joint: both chambers)"),
      Num("x0.w", B::kAny, "V", "valve memory"),
      Num("x0.th", B::kAny, "rad", "joint angle"),
      Num("x0.th_dot", B::kAny, "rad/s", "joint rate"),
      Sec("reference", "what is tracked: a pressure (chamber models, _kPa keys) or the joint angle (_rad keys)"),
      Of("reference.kind", T::kEnum, "sine | steps | random | levels | jump"),
      Num("reference.offset_kPa", B::kAny, "kPa", "sine, jump"),
      Num("reference.amplitude_kPa", B::kAny, "kPa", "sine, jump"),
      Num("reference.offset_rad", B::kAny, "rad", "sine, jump (joint)"),
      Num("reference.amplitude_rad", B::kAny, "rad", "sine, jump (joint)"),
      Num("reference.freq_hz", B::kNonNegative, "Hz", "sine, jump"),
      Num("reference.phase_rad", B::kAny, "rad", "sine"),
      Num("reference.low_kPa", B::kAny, "kPa", "steps, random, jump"),
      Num("reference.high_kPa", B::kAny, "kPa", "steps, random, jump"),
      Num("reference.low_rad", B::kAny, "rad", "steps, random, jump (joint)"),
      Num("reference.high_rad", B::kAny, "rad", "steps, random, jump (joint)"),
      Num("reference.hold_s", B::kPositive, "s", "steps, random"),
      Num("reference.cutoff_hz", B::kPositive, "Hz", "random"),
      Of("reference.seed", T::kSeed, "steps, random, jump"),
      Of("reference.times_s", T::kNumbers, "levels: ascending, the first 0 [s]"),
      Of("reference.levels_kPa", T::kNumbers, "levels: same length as times_s [kPa]"),
      Of("reference.levels_rad", T::kNumbers, "levels: same length as times_s [rad] (joint)"),
      Num("reference.mean_interval_s", B::kPositive, "s", "jump"),
      Sec("cost", "tracking cost weights"),
      Num("cost.alpha_p", B::kNonNegative, "1/MPa^2", "pressure tracking weight (pressure in MPa)"),
      Num("cost.alpha_u", B::kNonNegative, "1/V^2", "command effort weight"),
      Num("cost.alpha_w", B::kNonNegative, "1/V^2", "command change (u - w) weight"),
      Of("cost.penalty", T::kEnum, "quadratic | smooth_abs"),
      Num("cost.eps_p", B::kPositive, "MPa", "smooth_abs width for pressure (joint: angle [rad])"),
      Num("cost.eps_u", B::kPositive, "V", "smooth_abs width for commands"),
      Num("cost.udes", B::kAny, "V", "desired command"),
      Num("cost.alpha_th", B::kNonNegative, "1/rad^2", "joint angle tracking weight"),
      Num("cost.alpha_cc", B::kNonNegative, "1/MPa", "joint co-contraction weight"),
      Sec("bounds", "command bounds"),
      Num("bounds.u_min", B::kAny, "V", "lower command bound (< u_max)"),
      Num("bounds.u_max", B::kAny, "V", "upper command bound"),
      Sec("constraints", "each key present adds the constraint"),
      Num("constraints.p_max_kPa", B::kPositive, "kPa, absolute", "pressure ceiling"),
      Num("constraints.du_max", B::kPositive, "V", "|u_k - w_k| <= du_max"),
      Sec("hand", "only with problem: hand-40"),
      Int("hand.n_act", 1, 64, "actuators"),
      Of("hand.seed", T::kSeed, "draws each actuator's volume and reference"),
  };
  return table;
}

const KeySpec& Spec(const std::string& key) {
  for (const KeySpec& s : KeyTable())
    if (key == s.key) return s;
  throw std::logic_error("problem file key table has no " + key);  // a reader asks for a key the table lacks
}

/// The valid keys directly under `section` ("" for the top level).
std::vector<std::string> KeysUnder(const std::string& section) {
  std::vector<std::string> keys;
  const std::string prefix = section.empty() ? "" : section + ".";
  for (const KeySpec& s : KeyTable()) {
    const std::string k = s.key;
    if (k.compare(0, prefix.size(), prefix) == 0 && k.find('.', prefix.size()) == std::string::npos)
      keys.push_back(k.substr(prefix.size()));
  }
  return keys;
}

/// Reads r's key k as the table's number `table_key` (default: r.Key(k)).
bool ReadNumber(const MapReader& r, const std::string& k, double& out, const std::string& table_key = "") {
  const KeySpec& s = Spec(table_key.empty() ? r.Key(k) : table_key);
  return r.Number(k, out, s.bound, s.unit);
}

bool ReadInteger(const MapReader& r, const std::string& k, int& out) {
  const KeySpec& s = Spec(r.Key(k));
  return r.Integer(k, out, static_cast<int>(s.lo), static_cast<int>(s.hi));
}

std::optional<MapReader> Section(const MapReader& r, const std::string& k) { return r.Sub(k, KeysUnder(r.Key(k))); }

// ---- sections ----------------------------------------------------------------------

const std::vector<std::string> kParamKeys = KeysUnder("model.params");

void ReadParams(const MapReader& r, ParametricParams& p) {
  ReadNumber(r, "c2", p.c2, "model.params.c2");
  ReadNumber(r, "c3", p.c3, "model.params.c3");
  ReadNumber(r, "c4", p.c4, "model.params.c4");
  ReadNumber(r, "c5", p.c5, "model.params.c5");
  ReadNumber(r, "c6", p.c6, "model.params.c6");
  ReadNumber(r, "c7", p.c7, "model.params.c7");
  ReadNumber(r, "c8", p.c8, "model.params.c8");
  ReadNumber(r, "c9", p.c9, "model.params.c9");
  ReadNumber(r, "cg", p.cg, "model.params.cg");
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

// model.substeps: an integer, or for the thin-plate chamber the word auto.
void ReadSubsteps(const MapReader& m, ProblemConfig& c) {
  const bool joint = c.model == ModelKind::kJoint;
  const yaml::Entry* e = m.Find("substeps");
  if (e && e->value.IsScalar() && !yaml::IsNumber(e->value)) {
    if (e->value.Scalar() == "auto" && !joint) {
      c.integrator.substeps = kSubstepsAuto;
      return;
    }
    m.FailAt("substeps", fmt::format("expected an integer in 1 .. {}{}, got {}", kMaxRk4Substeps,
                                     joint ? " (auto is for the thin-plate chamber)" : " or auto", Found(e->value)));
  }
  ReadInteger(m, "substeps", joint ? c.joint_substeps : c.integrator.substeps);
}

void ReadModel(const MapReader& top, const Ctx& ctx, ProblemConfig& c) {
  const auto m = Section(top, "model");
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
  ReadNumber(*m, "volume_cm3", c.volume.volume_cm3);
  m->Enum("integrator", c.integrator.kind, kIntegrators);
  ReadSubsteps(*m, c);
  ReadNumber(*m, "rtol", c.integrator.rtol);
  ReadNumber(*m, "atol", c.integrator.atol);
  if (auto tp = Section(*m, "thinplate")) {
    ThinPlateParams& t = c.thinplate;
    ReadNumber(*tp, "a_seal", t.a_seal);
    ReadNumber(*tp, "delta", t.delta);
    if (auto v = Section(*tp, "valve")) {
      ReadNumber(*v, "a_max", t.valve.a_max);
      ReadNumber(*v, "a_leak", t.valve.a_leak);
      ReadNumber(*v, "b", t.valve.b);
      ReadNumber(*v, "k", t.valve.k);
      ReadNumber(*v, "u0", t.valve.u0);
    }
    if (auto g = Section(*tp, "gas")) {
      ReadNumber(*g, "kappa", t.gas.kappa);
      ReadNumber(*g, "R", t.gas.R);
      ReadNumber(*g, "M", t.gas.M);
      ReadNumber(*g, "T", t.gas.T);
      ReadNumber(*g, "C", t.gas.C);
      ReadNumber(*g, "Z", t.gas.Z);
    }
  }
  if (auto j = Section(*m, "joint")) {
    JointParams& p = c.joint;
    ReadNumber(*j, "area", p.area);
    ReadNumber(*j, "r_p", p.r_p);
    ReadNumber(*j, "l_mid", p.l_mid);
    ReadNumber(*j, "v_dead", p.v_dead);
    ReadNumber(*j, "inertia", p.inertia);
    ReadNumber(*j, "b_j", p.b_j);
    ReadNumber(*j, "k_j", p.k_j);
    ReadNumber(*j, "th_max", p.th_max);
  }
  if (m->Has("motion") && c.hand)
    m->FailAt("motion", "not used by hand-40: each actuator's volume is held over the horizon (drawn from hand.seed)");
  if (auto mo = Section(*m, "motion")) {
    VolumeConfig& v = c.volume;
    v.moving = true;
    mo->Bool("enabled", v.moving);
    ReadNumber(*mo, "base_cm3", v.base_cm3);
    ReadNumber(*mo, "area_m2", v.area_m2);
    ReadNumber(*mo, "l_mid_mm", v.l_mid_mm);
    ReadNumber(*mo, "l_amp_mm", v.l_amp_mm);
    ReadNumber(*mo, "freq_hz", v.freq_hz);
  }
}

void ReadReference(const MapReader& top, const std::string& base, ProblemConfig& c) {
  if (top.Has("reference") && c.hand)
    top.FailAt("reference", "not used by hand-40: each actuator draws its own sine or random reference from hand.seed");
  const auto r = Section(top, "reference");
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
  ReadNumber(*r, key("offset"), ref.offset);
  ReadNumber(*r, key("amplitude"), ref.amplitude);
  ReadNumber(*r, "freq_hz", ref.freq_hz);
  ReadNumber(*r, "phase_rad", ref.phase_rad);
  ReadNumber(*r, key("low"), ref.low);
  ReadNumber(*r, key("high"), ref.high);
  ReadNumber(*r, "hold_s", ref.hold_s);
  ReadNumber(*r, "cutoff_hz", ref.cutoff_hz);
  r->Seed("seed", ref.seed);
  r->Numbers("times_s", ref.times_s, "s");
  r->Numbers(key("levels"), ref.levels, unit);
  ReadNumber(*r, "mean_interval_s", ref.mean_interval_s);
}

void ReadRest(const MapReader& top, ProblemConfig& c) {
  if (auto s = Section(top, "supply")) {
    ReadNumber(*s, "pc_kPa", c.pc_kPa);
    ReadNumber(*s, "pr_kPa", c.pr_kPa);
  }
  if (auto h = Section(top, "horizon")) {
    ReadInteger(*h, "N", c.N);
    ReadNumber(*h, "dt", c.dt);
    ReadNumber(*h, "t0", c.t0);
  }
  if (auto x = Section(top, "x0")) {
    ReadNumber(*x, "p_kPa", c.x0_p_kPa);
    ReadNumber(*x, "w", c.x0_w);
    ReadNumber(*x, "th", c.x0_th);
    ReadNumber(*x, "th_dot", c.x0_th_dot);
  }
  if (auto k = Section(top, "cost")) {
    TrackingWeights& w = c.cost;
    ReadNumber(*k, "alpha_p", w.alpha_p);
    ReadNumber(*k, "alpha_u", w.alpha_u);
    ReadNumber(*k, "alpha_w", w.alpha_w);
    k->Enum("penalty", w.penalty, kPenalties);
    ReadNumber(*k, "eps_p", w.eps_p);
    ReadNumber(*k, "eps_u", w.eps_u);
    ReadNumber(*k, "udes", w.udes);
    ReadNumber(*k, "alpha_th", w.alpha_th);
    ReadNumber(*k, "alpha_cc", w.alpha_cc);
  }
  if (auto b = Section(top, "bounds")) {
    ReadNumber(*b, "u_min", c.u_min);
    ReadNumber(*b, "u_max", c.u_max);
  }
  if (auto k = Section(top, "constraints")) {
    if (ReadNumber(*k, "p_max_kPa", c.constraints.p_max_kPa)) c.constraints.has_p_max = true;
    if (ReadNumber(*k, "du_max", c.constraints.du_max)) c.constraints.has_du_max = true;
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
  const MapReader top(ctx.src, "", doc, YAML::Mark::null_mark(), KeysUnder(""));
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
  if (auto h = Section(top, "hand")) {
    if (!c.hand) top.FailAt("hand", fmt::format("only valid with problem: hand-40 (the base here is {})", base));
    ReadInteger(*h, "n_act", c.hand_config.n_act);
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

// ---- the key reference page ---------------------------------------------------------

const char* const kRules = R"(## Rules

- A problem file is one YAML mapping. `problem:` names the shipped problem to
  start from (default chamber-sine); every other key overrides one value of
  it, so a file only lists what differs.
- Every key is accepted whatever the model kind (a file may carry the
  thin-plate values of a parametric study); the exceptions are the unit-
  specific reference keys (`_kPa` for the chamber models, `_rad` for the
  joint), `hand` (needs problem: hand-40), and, for hand-40, `reference`,
  `model.volume_cm3` and `model.motion`, which hand-40 replaces by
  per-actuator values (seeded by hand.seed). kind joint cannot be combined
  with hand-40 or with an enabled motion (the joint derives its volumes), and
  its reference must stay within +-model.joint.th_max.
- Changing model.kind across joint / chamber replaces the base's reference by
  that of joint-1dof (resp. chamber-sine) before the file's reference keys
  apply, so an inherited reference is never read in the wrong unit.
- Strict: unknown or duplicate keys, wrong types (a quoted string or a
  mapping where a number is expected, a non-integer for an integer),
  NaN/infinity, out-of-range values, unknown words, malformed YAML and
  numbers of magnitude above 1e12 are errors naming the file, the dotted key,
  the expectation and what was found, with the line. Input limits (size,
  nodes, nesting): docs/yaml-limits.md.
- After mapping, the cross-field rules are checked (pc > pr, u_min < u_max,
  the parametric rate stays > 0 over the bounds...).
)";

std::string TypeName(const KeySpec& s) {
  switch (s.type) {
    case KeyType::kSection: return "section";
    case KeyType::kNumber: return "number";
    case KeyType::kInteger: return "integer";
    case KeyType::kSeed: return "integer";
    case KeyType::kString: return "string";
    case KeyType::kBool: return "true / false";
    case KeyType::kEnum: return "word";
    case KeyType::kNumbers: return "list of numbers";
  }
  return "?";
}

std::string RangeOf(const KeySpec& s) {
  switch (s.type) {
    case KeyType::kNumber:
      return s.bound == Bound::kPositive ? "> 0" : s.bound == Bound::kNonNegative ? ">= 0" : "finite";
    case KeyType::kInteger: return fmt::format("{} .. {}", s.lo, s.hi);
    case KeyType::kSeed: return "0 .. 2^64 - 1";
    case KeyType::kNumbers: return "finite";
    default: return "";
  }
}

/// The value at a dotted key of a complete problem file, as text ("" when absent).
std::string ValueAt(const YAML::Node& root, const std::string& key) {
  YAML::Node n = root;  // reset(), not =: assigning a Node writes into the tree
  std::size_t start = 0;
  for (std::size_t dot;; start = dot + 1) {
    dot = key.find('.', start);
    if (!n.IsMap()) return "";
    const YAML::Node& parent = n;
    const YAML::Node next = parent[key.substr(start, dot == std::string::npos ? std::string::npos : dot - start)];
    if (!next) return "";
    n.reset(next);
    if (dot == std::string::npos) break;
  }
  if (n.IsScalar()) return n.Scalar();
  if (!n.IsSequence()) return "";
  std::vector<std::string> items;
  for (const auto& item : n) items.push_back(item.Scalar());
  return "[" + yaml::Join(items) + "]";
}

}  // namespace

std::string ProblemFileKeysMarkdown() {
  const YAML::Node sine = YAML::Load(ProblemConfigToYaml(ShippedProblemConfig(kDefaultBase)));
  const YAML::Node joint = YAML::Load(ProblemConfigToYaml(ShippedProblemConfig("joint-1dof")));
  const YAML::Node hand = YAML::Load(ProblemConfigToYaml(ShippedProblemConfig("hand-40")));
  std::string md =
      "# Problem file keys\n\n"
      "<!-- Generated from the loader's key table (problems/problem_file.cc, KeyTable) by\n"
      "     PNEUMA_UPDATE_DOCS=1 build/tests/test_problems --gtest_filter='*KeyReference*'; do not edit. -->\n\n"
      "Every key a problem file accepts (`pneuma solve FILE.yaml`, studies, sweeps). Units are SI unless the "
      "key or the unit column says otherwise. The default is the value in chamber-sine, the default base "
      "(joint-only and hand-only keys: in joint-1dof and hand-40); a file overrides only what it lists.\n\n"
      "| key | type | unit | range | default | meaning |\n|---|---|---|---|---|---|\n";
  for (const KeySpec& s : KeyTable()) {
    std::string def;
    if (s.type != KeyType::kSection) {
      def = ValueAt(sine, s.key);
      if (def.empty() && !(def = ValueAt(joint, s.key)).empty()) def += " (joint-1dof)";
      if (def.empty() && !(def = ValueAt(hand, s.key)).empty()) def += " (hand-40)";
      if (def.empty()) def = "absent";
      if (def.size() > 40) def = def.substr(0, 37) + "...";
    }
    std::string doc = s.doc;
    for (std::size_t i = 0; (i = doc.find('|', i)) != std::string::npos; i += 2) doc.replace(i, 1, "\\|");
    for (std::size_t i = 0; (i = def.find('|', i)) != std::string::npos; i += 2) def.replace(i, 1, "\\|");
    md += fmt::format("| `{}` | {} | {} | {} | {} | {} |\n", s.key, TypeName(s), s.unit, RangeOf(s),
                      def.empty() ? "" : "`" + def + "`", doc);
  }
  return md + "\n" + kRules;
}

namespace {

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
  y += "# Pneuma problem file (docs/problem-files.md), written by ProblemConfigToYaml:\n";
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
  if (!joint && c.integrator.substeps == kSubstepsAuto)
    y += "  substeps: auto\n";
  else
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
