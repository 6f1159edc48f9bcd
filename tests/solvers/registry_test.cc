// Every registered solver on every shipped problem: each either explains why
// it does not support the problem or ends in a status, never a crash, with
// its commands inside the bounds and a finite cost whenever it reports success.
// A new backend is tested here for free.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

TEST(Registry, NamesAreUniqueAndListed) {
  std::set<std::string> seen;
  for (const auto& e : SolverRegistry()) {
    EXPECT_TRUE(seen.insert(e.name).second) << e.name;
    EXPECT_FALSE(e.description.empty()) << e.name;
    EXPECT_FALSE(e.supports.empty()) << e.name;
    if (e.available) {
      EXPECT_EQ(MakeSolver(e.name)->name(), e.name);
    }
  }
  EXPECT_THROW(MakeSolver("no-such-solver"), std::invalid_argument);
  try {
    MakeSolver("boxdp");
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("boxddp"), std::string::npos) << "the error lists the valid names";
  }
}

TEST(Registry, EverySolverOnEveryShippedProblem) {
  for (const auto& shipped : ShippedProblems()) {
    const Problem p = BuildProblem(ShippedProblemConfig(shipped.name));
    for (const auto& name : SolverNames()) {
      auto s = MakeSolver(name);
      s->Set("max_iterations", "60");
      if (auto why = s->ExplainUnsupported(p); !why.empty()) {
        EXPECT_THROW(s->Setup(p), std::invalid_argument) << name << " on " << shipped.name;
        continue;
      }
      s->Setup(p);
      const SolveResult& r = s->Solve(p);
      ASSERT_EQ(static_cast<int>(r.traj.us.size()), p.N) << name << " on " << shipped.name;
      for (const auto& u : r.traj.us) {
        for (int i = 0; i < p.nu(); ++i) {
          EXPECT_GE(u[i], p.u_min[i] - 1e-9) << name << " on " << shipped.name;
          EXPECT_LE(u[i], p.u_max[i] + 1e-9) << name << " on " << shipped.name;
        }
      }
      if (IsSuccess(r.status)) {
        EXPECT_TRUE(std::isfinite(r.cost)) << name << " on " << shipped.name;
      }
      EXPECT_STRNE(StatusName(r.status), "") << name;
    }
  }
}

TEST(Registry, InfeasibleConstraintsAreAStatusForAlDdp) {
  ProblemConfig c = ShippedProblemConfig("chamber-sine");
  c.constraints.has_p_max = true;
  c.constraints.p_max_kPa = 50;  // below x0's 101 kPa: no trajectory can satisfy it
  const Problem p = BuildProblem(c);
  auto s = MakeSolver("alddp");
  s->Setup(p);
  const SolveResult& r = s->Solve(p);
  EXPECT_FALSE(IsSuccess(r.status));
  EXPECT_GT(r.max_constraint_violation, 1e-3);
}

TEST(Registry, ActiveConstraintsAreMetByAlDdp) {
  ProblemConfig c = ShippedProblemConfig("chamber-sine");
  c.constraints.has_p_max = true;
  c.constraints.p_max_kPa = 450;
  c.constraints.has_du_max = true;
  c.constraints.du_max = 0.05;
  const Problem p = BuildProblem(c);
  auto al = MakeSolver("alddp");
  al->Setup(p);
  const SolveResult& r = al->Solve(p);
  ASSERT_TRUE(IsSuccess(r.status)) << r.message;
  EXPECT_LE(r.max_constraint_violation, 1e-6);
  // Both constraints must actually bind, or this test shows nothing.
  double p_peak = 0, du_peak = 0;
  for (int k = 0; k <= p.N; ++k) p_peak = std::max(p_peak, r.traj.xs[k][0] * 1e3);
  for (int k = 0; k < p.N; ++k) du_peak = std::max(du_peak, std::abs(r.traj.us[k][0] - r.traj.xs[k][1]));
  EXPECT_GT(p_peak, 450 - 1e-3);
  EXPECT_GT(du_peak, 0.05 - 1e-6);
}

}  // namespace
}  // namespace pneuma
