#pragma once
// Factories of the Ipopt backends. Only solvers/ipopt/ includes Ipopt headers.
#include <memory>

#include "pneuma/solvers/solver.h"

namespace pneuma {

/// Multiple shooting on the discrete map F.
std::unique_ptr<Solver> MakeIpoptMultipleShooting();
/// Direct collocation on the continuous dynamics.
std::unique_ptr<Solver> MakeIpoptCollocation();
/// True when Pneuma was built with Ipopt.
bool IpoptAvailable();

}  // namespace pneuma
