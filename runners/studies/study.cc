#include "pneuma/runners/studies/study.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/problem_file.h"
#include "pneuma/problems/registry.h"
#include "pneuma/common/yaml_fields.h"
#include "pneuma/runners/studies/winner.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {

std::string HashHex(const std::string& text) {
  uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return fmt::format("{:016x}", h);
}

void AddStudyProblem(StudySpec& spec, const std::string& name_or_file) {
  StudyProblem p;
  p.label = name_or_file;
  p.config = ResolveProblem(name_or_file);
  p.yaml = ProblemConfigToYaml(p.config);
  p.hash = HashHex(p.yaml);
  spec.problems.push_back(std::move(p));
}

namespace {

using yaml_fields::As;
using yaml_fields::Fail;

std::vector<std::string> StringList(const YAML::Node& n, const std::string& file, const std::string& key) {
  if (!n.IsSequence()) Fail(file, key, "expected a list of names");
  std::vector<std::string> out;
  for (const auto& item : n) {
    if (!item.IsScalar()) Fail(file, key, "expected a list of names");
    out.push_back(item.Scalar());
  }
  if (out.empty()) Fail(file, key, "expected at least one entry");
  return out;
}

std::unique_ptr<Solver> MakeSolverFor(const std::string& name, const std::string& file, const std::string& key) {
  try {
    return MakeSolver(name);
  } catch (const std::invalid_argument& e) {
    Fail(file, key, e.what());  // "unknown solver 'x'; valid solvers: ..."
  }
}

}  // namespace

StudySpec LoadStudyFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw std::invalid_argument(fmt::format("{}: cannot read the study file (no such file)", path));
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  if (in) text << in.rdbuf();
  if (!in || in.bad()) throw std::invalid_argument(fmt::format("{}: cannot read the study file", path));
  return ParseStudyYaml(text.str(), path, std::filesystem::path(path).parent_path().string());
}

StudySpec ParseStudyYaml(const std::string& text, const std::string& path, const std::string& base_dir) {
  YAML::Node root;
  try {
    // Load, not LoadAll: yaml-cpp 0.7's LoadAll never returns on text such as
    // ",A" (found by fuzz_study_yaml; see LoadDocument in problem_file.cc).
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(fmt::format("{}: malformed YAML: {}", path, e.what()));
  }
  if (!root.IsMap()) Fail(path, "(top level)", "expected a mapping with problems, solvers, repeat, rule, settings");
  StudySpec spec;
  spec.origin = path;
  const std::filesystem::path dir(base_dir);
  static const std::set<std::string> kKeys = {"name",     "problems", "solvers", "repeat",      "rule",
                                              "settings", "sweep",    "modes",   "closed_loop", "feasibility_tolerance"};
  std::set<std::string> seen;
  for (const auto& kv : root) {
    if (!kv.first.IsScalar()) Fail(path, "(top level)", "expected key names, got a sequence or mapping as a key");
    const std::string key = kv.first.Scalar();
    if (!kKeys.count(key)) Fail(path, key, "unknown key; valid: name, problems, solvers, repeat, rule, feasibility_tolerance, settings, sweep, modes, closed_loop");
    if (!seen.insert(key).second) Fail(path, key, "duplicate key");
  }
  try {
    if (root["name"]) spec.name = As<std::string>(root["name"], path, "name", "a string");
    if (root["problems"]) {
      for (const auto& name : StringList(root["problems"], path, "problems")) {
        if (IsShippedProblem(name)) AddStudyProblem(spec, name);
        else AddStudyProblem(spec, (dir / name).string());
      }
    }
    if (root["solvers"]) {
      spec.solvers = StringList(root["solvers"], path, "solvers");
      for (const auto& s : spec.solvers) MakeSolverFor(s, path, "solvers");  // throws listing the valid names
    }
    if (root["repeat"]) {
      const char* what = "an integer in [1, 1000]";
      spec.repeat = As<int>(root["repeat"], path, "repeat", what);
      if (spec.repeat < 1 || spec.repeat > kMaxStudyRepeat)
        Fail(path, "repeat", fmt::format("expected {}, got {}", what, spec.repeat));
    }
    if (root["rule"]) {
      spec.rule = As<std::string>(root["rule"], path, "rule", "best-cost, realtime:MS, tracking or tracking-within:MS");
      spec.rule_given = true;
      try {
        RankRule::Parse(spec.rule);
      } catch (const std::invalid_argument& e) {
        Fail(path, "rule", e.what());
      }
    }
    if (root["feasibility_tolerance"]) {
      const char* what = "a finite number >= 0";
      spec.feasibility_tolerance = As<double>(root["feasibility_tolerance"], path, "feasibility_tolerance", what);
      if (!(spec.feasibility_tolerance >= 0 && std::isfinite(spec.feasibility_tolerance)))
        Fail(path, "feasibility_tolerance", fmt::format("expected {}, got {}", what, spec.feasibility_tolerance));
    }
    if (root["settings"]) {
      if (!root["settings"].IsMap()) Fail(path, "settings", "expected {solver: {key: value}}");
      for (const auto& s : root["settings"]) {
        const std::string solver = As<std::string>(s.first, path, "settings", "a solver name as the key");
        auto probe = MakeSolverFor(solver, path, "settings." + solver);
        if (!s.second.IsMap()) Fail(path, "settings." + solver, "expected {key: value}");
        for (const auto& kv : s.second) {
          const std::string k = As<std::string>(kv.first, path, "settings." + solver, "a setting name as the key");
          const std::string v = As<std::string>(kv.second, path, "settings." + solver + "." + k, "a scalar value");
          try {
            probe->Set(k, v);
          } catch (const std::exception& e) {
            Fail(path, "settings." + solver + "." + k, e.what());
          }
          spec.settings[solver][k] = v;
        }
      }
    }
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(fmt::format("{}: {}", path, e.what()));
  }
  return spec;
}

std::vector<StudyEntry> EnumerateEntries(const StudySpec& spec, std::vector<SkippedPair>* skipped) {
  std::vector<StudyEntry> entries;
  for (size_t pi = 0; pi < spec.problems.size(); ++pi) {
    const Problem problem = BuildProblem(spec.problems[pi].config);
    for (const auto& solver_name : spec.solvers) {
      auto solver = MakeSolver(solver_name);
      std::string settings_text;
      auto it = spec.settings.find(solver_name);
      if (it != spec.settings.end())
        for (const auto& [k, v] : it->second) {
          solver->Set(k, v);
          settings_text += k + "=" + v + ";";
        }
      if (auto why = solver->ExplainUnsupported(problem); !why.empty()) {
        if (skipped) skipped->push_back({static_cast<int>(pi), solver_name, why});
        continue;
      }
      for (int r = 0; r < spec.repeat; ++r) {
        StudyEntry e;
        e.index = static_cast<int>(entries.size());
        e.problem = static_cast<int>(pi);
        e.solver = solver_name;
        e.repeat = r;
        e.key = HashHex(spec.problems[pi].hash + "|" + solver_name + "|" + settings_text + "|" + std::to_string(r));
        entries.push_back(std::move(e));
      }
    }
  }
  return entries;
}

std::string StudyHash(const StudySpec& spec) {
  std::string text = spec.name + "|" + std::to_string(spec.repeat);
  for (const auto& p : spec.problems) text += "|" + p.hash;
  for (const auto& s : spec.solvers) text += "|" + s;
  for (const auto& [s, kv] : spec.settings)
    for (const auto& [k, v] : kv) text += "|" + s + "." + k + "=" + v;
  return HashHex(text);
}

}  // namespace pneuma
