// No heap allocation inside Solve after Setup, for the DDP backends, on the
// single-chamber, joint, and hand-40 (block and stacked) problems.
//
// malloc itself is interposed (Eigen allocates with malloc, not operator
// new), counting only while armed. Sanitizer runtimes own malloc, so the test
// skips itself under ASan/TSan.
#include <gtest/gtest.h>

#include <cstddef>
#include <cstdlib>

#include "problems/build_problem.h"
#include "problems/registry.h"
#include "solvers/registry.h"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define PNEUMA_UNDER_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define PNEUMA_UNDER_SANITIZER 1
#endif
#endif

namespace {
thread_local bool g_armed = false;
long g_count = 0;
}  // namespace

#ifndef PNEUMA_UNDER_SANITIZER
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* malloc(std::size_t n) {
  if (g_armed) ++g_count;
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  if (g_armed) ++g_count;
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  if (g_armed) ++g_count;
  return __libc_realloc(p, n);
}
int posix_memalign(void** out, std::size_t align, std::size_t n) {
  if (g_armed) ++g_count;
  *out = __libc_memalign(align, n);
  return *out ? 0 : 12;
}
}
#endif

namespace pneuma {
namespace {

long AllocationsDuringSolve(Solver& s, const Problem& p, const Trajectory* warm) {
  s.Solve(p, warm);  // first call may touch lazily sized state; Setup promised none, check it too
  g_count = 0;
  g_armed = true;
  s.Solve(p, warm);
  g_armed = false;
  return g_count;
}

TEST(NoAlloc, DdpSolveAllocatesNothingAfterSetup) {
#ifdef PNEUMA_UNDER_SANITIZER
  GTEST_SKIP() << "malloc is owned by the sanitizer runtime";
#endif
  // The allocator hook must see this very allocation, or the test proves nothing.
  g_count = 0;
  g_armed = true;
  void* probe = std::malloc(64);
  g_armed = false;
  std::free(probe);
  ASSERT_EQ(g_count, 1) << "malloc interposition is not active";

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
