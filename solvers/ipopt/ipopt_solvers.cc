#include "solvers/ipopt/ipopt_solvers.h"
#include <stdexcept>
namespace pneuma {
std::unique_ptr<Solver> MakeIpoptMultipleShooting() { throw std::logic_error("ipopt-ms not built"); }
std::unique_ptr<Solver> MakeIpoptCollocation() { throw std::logic_error("ipopt-dircol not built"); }
bool IpoptAvailable() { return false; }
}
