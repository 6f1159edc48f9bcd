#pragma once
// The shipped benchmark problems (docs/problem-files.md, "Shipped problems").
#include <string>
#include <vector>

#include "pneuma/problems/problem_config.h"

namespace pneuma {

struct ShippedProblem {
  std::string name;
  std::string description;  ///< one line
};

/// Every shipped problem, in the spec's order.
const std::vector<ShippedProblem>& ShippedProblems();
/// The configuration of a shipped problem; throws std::invalid_argument listing the valid names.
ProblemConfig ShippedProblemConfig(const std::string& name);
/// True when `name` is a shipped problem.
bool IsShippedProblem(const std::string& name);

}  // namespace pneuma
