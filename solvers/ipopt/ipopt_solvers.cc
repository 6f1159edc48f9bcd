// The factories of the registry's Ipopt entries.
#include "pneuma/solvers/ipopt/ipopt_solvers.h"

#include "pneuma/solvers/ipopt/collocation.h"
#include "pneuma/solvers/ipopt/multiple_shooting.h"

namespace pneuma {

std::unique_ptr<Solver> MakeIpoptMultipleShooting() { return std::make_unique<ipopt::IpoptMultipleShooting>(); }
std::unique_ptr<Solver> MakeIpoptCollocation() { return std::make_unique<ipopt::IpoptCollocation>(); }
bool IpoptAvailable() { return true; }

}  // namespace pneuma
