#pragma once
// The two shipped path constraints, usable from YAML (constraints: {...}).
#include <memory>
#include <vector>

#include "pneuma/problems/constraints.h"

namespace pneuma {

/// p_i <= p_max for the listed pressure states (MPa), at every node 0..N.
std::shared_ptr<const PathConstraint> MakePressureCeiling(std::vector<int> pressure_index, double p_max_mpa);

/// |u_j - w_j| <= du_max [V] for the listed (command, memory-state) pairs, at k < N.
std::shared_ptr<const PathConstraint> MakeRateLimit(std::vector<int> u_index, std::vector<int> w_index,
                                                    double du_max);

}  // namespace pneuma
