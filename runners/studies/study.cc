#include "pneuma/runners/studies/study.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <system_error>

#include "pneuma/common/yaml_reader.h"
#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/problem_file.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/studies/rank_rule.h"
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

using yaml::MapReader;

std::unique_ptr<Solver> MakeSolverFor(const MapReader& r, const std::string& name, const std::string& key) {
  try {
    return MakeSolver(name);
  } catch (const std::invalid_argument& e) {
    r.FailAt(key, e.what());  // "unknown solver 'x'; valid solvers: ..."
  }
}

void ReadSettings(const MapReader& settings, StudySpec& spec) {
  for (const yaml::Entry& s : settings.entries()) {
    auto probe = MakeSolverFor(settings, s.key, s.key);
    const auto kv = settings.SubAnyKeys(s.key, "setting names as keys ({key: value})");
    for (const yaml::Entry& k : kv->entries()) {
      std::string v;
      kv->String(k.key, v, "a scalar value");
      try {
        probe->Set(k.key, v);
      } catch (const std::exception& e) {
        kv->FailAt(k.key, e.what());
      }
      spec.settings[s.key][k.key] = v;
    }
  }
}

}  // namespace

std::string ReadStudyText(const std::string& path) {
  std::string text, why;
  if (!yaml::ReadTextFile(path, text, why, "a study file is a few kB"))
    throw yaml::YamlError(fmt::format("{}: cannot read the study file: {}", path, why));
  return text;
}

StudySpec LoadStudyFile(const std::string& path) {
  return ParseStudyYaml(ReadStudyText(path), path, std::filesystem::path(path).parent_path().string());
}

StudySpec ParseStudyYaml(const std::string& text, const std::string& path, const std::string& base_dir) {
  const yaml::Source src{path, ""};
  const YAML::Node doc = yaml::LoadDocument(src, text, "study keys (problems, solvers, repeat, ...)");
  const MapReader top(src, "", doc, YAML::Mark::null_mark(), kStudyFileKeys);
  StudySpec spec;
  spec.origin = path;
  const std::filesystem::path dir(base_dir);
  top.String("name", spec.name);
  std::vector<std::string> problems;
  if (top.Strings("problems", problems, "shipped problem names or problem files"))
    for (const auto& name : problems) AddStudyProblem(spec, IsShippedProblem(name) ? name : (dir / name).string());
  if (top.Strings("solvers", spec.solvers, "solver names"))
    for (const auto& s : spec.solvers) MakeSolverFor(top, s, "solvers");  // throws listing the valid names
  top.Integer("repeat", spec.repeat, 1, kMaxStudyRepeat);
  if (top.String("rule", spec.rule, "best-cost, realtime:MS, tracking or tracking-within:MS")) {
    spec.rule_given = true;
    try {
      RankRule::Parse(spec.rule);
    } catch (const std::invalid_argument& e) {
      top.FailAt("rule", e.what());
    }
  }
  if (top.Number("feasibility_tolerance", spec.feasibility_tolerance, yaml::Bound::kNonNegative))
    if (!std::isfinite(spec.feasibility_tolerance)) top.FailAt("feasibility_tolerance", "expected a finite number >= 0");
  if (const auto settings = top.SubAnyKeys("settings", "solver names as keys ({solver: {key: value}})"))
    ReadSettings(*settings, spec);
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
