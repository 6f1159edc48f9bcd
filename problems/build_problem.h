#pragma once
// ProblemConfig -> Problem: the one place that maps configuration onto models.
#include "pneuma/problems/ocp.h"
#include "pneuma/problems/problem_config.h"

namespace pneuma {

/// Throws std::invalid_argument (with the config key) when the config is invalid.
Problem BuildProblem(const ProblemConfig& config);

}  // namespace pneuma
