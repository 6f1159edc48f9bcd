#pragma once
// A prior for how long a study entry takes, in relative units, so progress
// ETAs weigh a hand-40 Ipopt entry as the hours it is and a chamber DDP solve
// as the milliseconds it is. Only ratios matter: the progress line calibrates
// the units against the wall time of the entries already done.
#include <string>

#include "pneuma/problems/problem_config.h"

namespace pneuma {

/// Relative cost of one open-loop solve of `config` by `solver`.
double ExpectedSolveCost(const ProblemConfig& config, const std::string& solver);

/// Relative cost of a closed-loop run of duration_s (one warm-started plan
/// per tick).
double ExpectedClosedLoopCost(const ProblemConfig& config, const std::string& solver, double duration_s);

}  // namespace pneuma
