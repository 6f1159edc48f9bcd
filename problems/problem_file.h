#pragma once
// YAML problem files (spec problems.md section 5). The supported keys are
// documented at the top of problem_file.cc.
#include <stdexcept>
#include <string>

#include "pneuma/problems/problem_config.h"

namespace pneuma {

/// Error in a problem file: the message names the file, the key and what was expected.
struct ProblemFileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Reads a problem file: `problem:` names the shipped base (default chamber-sine),
/// every other key overrides it. Throws ProblemFileError.
ProblemConfig LoadProblemFile(const std::string& path);
/// The same from YAML text; `origin` names the source in error messages.
/// A relative model.params_file resolves against the current directory.
ProblemConfig ParseProblemYaml(const std::string& text, const std::string& origin);
/// The same, with a relative model.params_file resolved against `base_dir`
/// (LoadProblemFile passes the problem file's directory).
ProblemConfig ParseProblemYaml(const std::string& text, const std::string& origin, const std::string& base_dir);

/// A shipped problem name, or a path to a YAML file.
ProblemConfig ResolveProblem(const std::string& name_or_file);

/// A complete problem file (every key spelled out) that ParseProblemYaml reads
/// back to the same configuration: for studies and reproducibility. Exceptions,
/// which never change the built problem: a disabled constraint's value, the
/// RK4 substeps of the model kind not in use (model.substeps is the joint's
/// for kind joint, the thin-plate integrator's otherwise) and, for hand
/// problems, the reference and volume that each actuator draws for itself.
std::string ProblemConfigToYaml(const ProblemConfig& config);

}  // namespace pneuma
