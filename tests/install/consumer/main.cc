// Solves chamber-sine through the installed package; exits 0 on convergence.
#include <cstdio>

#include "problems/build_problem.h"
#include "problems/registry.h"
#include "solvers/registry.h"

int main() {
  const pneuma::Problem p = pneuma::BuildProblem(pneuma::ShippedProblemConfig("chamber-sine"));
  auto s = pneuma::MakeSolver("boxddp");
  s->Setup(p);
  const pneuma::SolveResult& r = s->Solve(p);
  std::printf("consumer: %s J=%.10g\n", pneuma::StatusName(r.status), r.cost);
  return pneuma::IsSuccess(r.status) ? 0 : 1;
}
