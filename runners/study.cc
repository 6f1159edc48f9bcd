#include "runners/study.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <set>
#include <stdexcept>

#include "problems/build_problem.h"
#include "problems/problem_file.h"
#include "problems/registry.h"
#include "solvers/registry.h"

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

[[noreturn]] void Fail(const std::string& file, const std::string& key, const std::string& what) {
  throw std::invalid_argument(fmt::format("{}: {}: {}", file, key, what));
}

std::vector<std::string> StringList(const YAML::Node& n, const std::string& file, const std::string& key) {
  if (!n.IsSequence()) Fail(file, key, "expected a list of names");
  std::vector<std::string> out;
  for (const auto& item : n) {
    if (!item.IsScalar()) Fail(file, key, "expected a list of names");
    out.push_back(item.as<std::string>());
  }
  if (out.empty()) Fail(file, key, "expected at least one entry");
  return out;
}

}  // namespace

StudySpec LoadStudyFile(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw std::invalid_argument(fmt::format("{}: cannot read the study file", path));
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(fmt::format("{}: malformed YAML: {}", path, e.what()));
  }
  if (!root.IsMap()) Fail(path, "(top level)", "expected a mapping with problems, solvers, repeat, rule, settings");
  StudySpec spec;
  spec.origin = path;
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  static const std::set<std::string> kKeys = {"name",     "problems", "solvers", "repeat",     "rule",
                                              "settings", "sweep",    "modes",   "closed_loop"};
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    if (!kKeys.count(key)) Fail(path, key, "unknown key; valid: name, problems, solvers, repeat, rule, settings, sweep, modes, closed_loop");
  }
  try {
    if (root["name"]) spec.name = root["name"].as<std::string>();
    if (root["problems"]) {
      for (const auto& name : StringList(root["problems"], path, "problems")) {
        if (IsShippedProblem(name)) AddStudyProblem(spec, name);
        else AddStudyProblem(spec, (dir / name).string());
      }
    }
    if (root["solvers"]) {
      spec.solvers = StringList(root["solvers"], path, "solvers");
      for (const auto& s : spec.solvers) MakeSolver(s);  // throws listing the valid names
    }
    if (root["repeat"]) {
      if (!root["repeat"].IsScalar()) Fail(path, "repeat", "expected an integer >= 1");
      spec.repeat = root["repeat"].as<int>();
      if (spec.repeat < 1) Fail(path, "repeat", fmt::format("expected an integer >= 1, got {}", spec.repeat));
    }
    if (root["rule"]) spec.rule = root["rule"].as<std::string>();
    if (root["settings"]) {
      if (!root["settings"].IsMap()) Fail(path, "settings", "expected {solver: {key: value}}");
      for (const auto& s : root["settings"]) {
        const std::string solver = s.first.as<std::string>();
        auto probe = MakeSolver(solver);
        if (!s.second.IsMap()) Fail(path, "settings." + solver, "expected {key: value}");
        for (const auto& kv : s.second) {
          const std::string k = kv.first.as<std::string>(), v = kv.second.as<std::string>();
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

std::vector<StudyEntry> EnumerateEntries(const StudySpec& spec, std::vector<std::string>* skipped) {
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
        if (skipped) skipped->push_back(fmt::format("{}/{}: {}", spec.problems[pi].config.name, solver_name, why));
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
