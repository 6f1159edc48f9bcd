#pragma once
// Counts heap allocations made by the calling thread while armed, by
// interposing malloc itself (Eigen allocates with malloc, and operator new
// calls it). Include from exactly ONE source file of a test binary: it defines
// the C allocation functions. Sanitizer runtimes own malloc, so the counter is
// off under ASan/TSan (kMallocCounterActive false; tests skip).
#include <cstddef>
#include <cstdlib>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define PNEUMA_UNDER_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define PNEUMA_UNDER_SANITIZER 1
#endif
#endif

namespace pneuma::test {
inline thread_local bool g_malloc_armed = false;
inline long g_malloc_count = 0;
#ifdef PNEUMA_UNDER_SANITIZER
inline constexpr bool kMallocCounterActive = false;
#else
inline constexpr bool kMallocCounterActive = true;
#endif

/// Allocations made by this thread inside f().
template <class F>
long CountAllocations(F&& f) {
  g_malloc_count = 0;
  g_malloc_armed = true;
  f();
  g_malloc_armed = false;
  return g_malloc_count;
}

/// True when the interposition really sees this thread's allocations.
inline bool MallocCounterWorks() {
  void* probe = nullptr;
  const long n = CountAllocations([&] { probe = std::malloc(64); });
  std::free(probe);
  return n == 1;
}
}  // namespace pneuma::test

#ifndef PNEUMA_UNDER_SANITIZER
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* malloc(std::size_t n) {
  if (pneuma::test::g_malloc_armed) ++pneuma::test::g_malloc_count;
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  if (pneuma::test::g_malloc_armed) ++pneuma::test::g_malloc_count;
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  if (pneuma::test::g_malloc_armed) ++pneuma::test::g_malloc_count;
  return __libc_realloc(p, n);
}
int posix_memalign(void** out, std::size_t align, std::size_t n) {
  if (pneuma::test::g_malloc_armed) ++pneuma::test::g_malloc_count;
  *out = __libc_memalign(align, n);
  return *out ? 0 : 12;
}
}
#endif
