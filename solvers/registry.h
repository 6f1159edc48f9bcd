#pragma once
// The one table of solver backends: drives `pneuma solvers`, --solver NAME and
// the tests that loop over every solver. No if-chains over names elsewhere.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pneuma/solvers/solver.h"

namespace pneuma {

struct SolverEntry {
  std::string name;
  std::string description;  ///< one line: method
  std::string supports;     ///< one line: bounds, constraints, problem kinds
  std::function<std::unique_ptr<Solver>()> make;
  bool available = true;    ///< false when an optional backend was not built
};

const std::vector<SolverEntry>& SolverRegistry();
/// Throws std::invalid_argument listing the valid names.
std::unique_ptr<Solver> MakeSolver(const std::string& name);
std::vector<std::string> SolverNames();

}  // namespace pneuma
