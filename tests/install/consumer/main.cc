// Solves chamber-sine through the installed package; exits 0 on convergence.
// Headers come as <pneuma/...>, so they cannot clash with a consumer's own
// problems/ or solvers/ folders (this project has a problems/ folder of its own).
#include <cstdio>

#include <pneuma/problems/build_problem.h>
#include <pneuma/problems/registry.h>
#include <pneuma/solvers/registry.h>

int main() {
  const pneuma::Problem p = pneuma::BuildProblem(pneuma::ShippedProblemConfig("chamber-sine"));
  auto s = pneuma::MakeSolver("boxddp");
  s->Setup(p);
  const pneuma::SolveResult& r = s->Solve(p);
  std::printf("consumer: %s J=%.10g\n", pneuma::StatusName(r.status), r.cost);
  return pneuma::IsSuccess(r.status) ? 0 : 1;
}
