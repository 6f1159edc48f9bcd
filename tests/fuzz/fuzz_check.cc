#include <cstdio>
#include <cstdlib>

#include "tests/fuzz/fuzz_targets.h"

namespace pneuma::fuzz {

void FuzzCheck(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz invariant broken: %s\n", what);
  std::abort();  // libFuzzer saves the input as a crash; the replay test dies
}

}  // namespace pneuma::fuzz
