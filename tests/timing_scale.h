#pragma once
// Sanitizer builds run the code several times slower (process start-up too:
// shadow memory, instrumented libraries). Tests that wait on real time
// stretch their waits and run lengths by kTimingScale; their assertions stay
// the same. 1 in normal builds; scripts/ci_sanitize.sh builds the others.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define PNEUMA_TEST_UNDER_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define PNEUMA_TEST_UNDER_SANITIZER 1
#endif
#endif

namespace pneuma_test {
#ifdef PNEUMA_TEST_UNDER_SANITIZER
inline constexpr int kTimingScale = 3;
#else
inline constexpr int kTimingScale = 1;
#endif
}  // namespace pneuma_test
