// libFuzzer's entry point for one target: built once per fuzz_* executable
// with PNEUMA_FUZZ_TARGET naming the function (tests/fuzz/CMakeLists.txt).
#include "tests/fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pneuma::fuzz::PNEUMA_FUZZ_TARGET(data, size);
}
