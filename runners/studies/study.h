#pragma once
// A study: problems x solvers x repeats, each entry identified by a stable
// key so runs can be resumed, sharded and merged.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "pneuma/problems/problem_config.h"

namespace pneuma {

struct StudyProblem {
  std::string label;        ///< shipped name or file path as given
  ProblemConfig config;
  std::string yaml;         ///< the complete problem file (ProblemConfigToYaml)
  std::string hash;         ///< of yaml: identifies the exact problem
};

struct StudySpec {
  std::string name = "default";
  std::string origin;       ///< file it came from (empty: built from flags)
  std::vector<StudyProblem> problems;
  std::vector<std::string> solvers;
  /// Per-solver settings (solver --set): solver -> key -> value.
  std::map<std::string, std::map<std::string, std::string>> settings;
  int repeat = 3;
  std::string rule = "best-cost";       ///< winner rule (runners/studies/rank_rule.h)
  bool rule_given = false;              ///< the file named a rule
  double feasibility_tolerance = 1e-6;  ///< largest violation a ranked solve may have
};

struct StudyEntry {
  int index = 0;            ///< position in the study's deterministic order
  int problem = 0;          ///< index into StudySpec::problems
  std::string solver;
  int repeat = 0;
  std::string key;          ///< hash of problem + solver + settings + repeat
};

/// Repeats per entry above this are a typo, not a study (each repeat is a
/// solve; the entries are enumerated in memory).
inline constexpr int kMaxStudyRepeat = 1000;

/// The top-level keys of a study file (a sweep file adds sweep, modes, closed_loop).
inline const std::vector<std::string> kStudyFileKeys = {"name",     "problems", "solvers", "repeat",     "rule",
                                                        "settings", "sweep",    "modes",   "closed_loop", "feasibility_tolerance"};

/// The text of a study or sweep file: a regular file of at most 16 MiB, else
/// std::invalid_argument naming the file and why.
std::string ReadStudyText(const std::string& path);
/// Reads a study file. Keys: name, problems (list of shipped names or problem
/// files relative to the study file), solvers (list), repeat (1..1000), rule,
/// feasibility_tolerance (>= 0, default 1e-6), settings ({solver: {key: value}}). Throws std::invalid_argument naming the
/// file and key (ProblemFileError for a bad problem file it names).
StudySpec LoadStudyFile(const std::string& path);
/// The same from YAML text: `origin` names it in messages (and becomes
/// StudySpec::origin), relative problem files resolve against `base_dir`.
StudySpec ParseStudyYaml(const std::string& text, const std::string& origin, const std::string& base_dir);
/// Adds a problem by shipped name or file path.
void AddStudyProblem(StudySpec& spec, const std::string& name_or_file);
/// A (problem, solver) pair the study does not run: the solver does not support the problem.
struct SkippedPair {
  int problem = 0;  ///< index into StudySpec::problems
  std::string solver, reason;
};

/// Every (problem, solver, repeat) whose solver supports the problem, in a fixed order.
/// `skipped` receives the unsupported pairs with the reason.
std::vector<StudyEntry> EnumerateEntries(const StudySpec& spec, std::vector<SkippedPair>* skipped = nullptr);
/// Hash identifying the whole study (problems, solvers, settings, repeat).
std::string StudyHash(const StudySpec& spec);
/// 64-bit FNV-1a as 16 hex digits.
std::string HashHex(const std::string& text);

}  // namespace pneuma
