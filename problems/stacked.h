#pragma once
// Adapters that view independent blocks as one dense problem: the stacked
// form a non-separable solver sees, so the two paths can be compared.
#include <memory>
#include <vector>

#include "pneuma/problems/constraints.h"
#include "pneuma/problems/cost.h"
#include "pneuma/problems/dynamics.h"

namespace pneuma {

/// Offsets of block b in the stacked vectors.
struct BlockLayout {
  std::vector<int> x, u, exo, ref;  ///< size blocks+1 (prefix sums)
};

std::shared_ptr<const Dynamics> StackDynamics(std::vector<std::shared_ptr<const Dynamics>> blocks, BlockLayout layout);
std::shared_ptr<const Cost> StackCosts(std::vector<std::shared_ptr<const Cost>> blocks, BlockLayout layout);
/// One stacked constraint per block constraint, acting on that block's slice.
std::shared_ptr<const PathConstraint> SliceConstraint(std::shared_ptr<const PathConstraint> c, int block,
                                                      BlockLayout layout);

}  // namespace pneuma
