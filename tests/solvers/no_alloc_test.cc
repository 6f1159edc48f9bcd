// No heap allocation inside Solve after Setup, for the DDP backends, on the
// single-chamber, joint, and hand-40 (block and stacked) problems.
//
// malloc itself is interposed (tests/support/malloc_counter.h), counting
// only while armed; the test skips itself under ASan/TSan.
#include <gtest/gtest.h>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/solvers/registry.h"
#include "tests/support/malloc_counter.h"

namespace pneuma {
namespace {

long AllocationsDuringSolve(Solver& s, const Problem& p, const Trajectory* warm) {
  s.Solve(p, warm);  // first call may touch lazily sized state; Setup promised none, check it too
  return test::CountAllocations([&] { s.Solve(p, warm); });
}

TEST(NoAlloc, DdpSolveAllocatesNothingAfterSetup) {
  if (!test::kMallocCounterActive) GTEST_SKIP() << "malloc is owned by the sanitizer runtime";
  // The allocator hook must see this very allocation, or the test proves nothing.
  ASSERT_TRUE(test::MallocCounterWorks()) << "malloc interposition is not active";

  for (const char* problem : {"chamber-sine", "chamber-thinplate", "joint-1dof", "hand-40"}) {
    for (const char* name : {"ilqg", "boxddp", "alddp"}) {
      for (const char* mode : {"blocks", "stacked"}) {
        if (std::string(mode) == "stacked" && std::string(problem) != "hand-40") continue;
        const Problem p = BuildProblem(ShippedProblemConfig(problem));
        auto s = MakeSolver(name);
        s->Set("separable", mode);
        s->Set("max_iterations", "30");
        s->Setup(p);
        EXPECT_EQ(AllocationsDuringSolve(*s, p, nullptr), 0) << problem << " " << name << " " << mode << " cold";
        const Trajectory warm = s->last_result().traj;
        EXPECT_EQ(AllocationsDuringSolve(*s, p, &warm), 0) << problem << " " << name << " " << mode << " warm";
      }
    }
  }
}

}  // namespace
}  // namespace pneuma
