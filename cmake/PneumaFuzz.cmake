# PNEUMA_FUZZ=ON: libFuzzer targets (tests/fuzz/, executables fuzz_*). Every
# Pneuma target is then compiled with coverage feedback for libFuzzer plus
# AddressSanitizer and UndefinedBehaviorSanitizer (UB aborts, so libFuzzer
# records it as a crash). Dependencies stay the Debian builds (gcc,
# uninstrumented): only our code is fuzzed. scripts/ci_fuzz.sh drives it.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR
    "PNEUMA_FUZZ=ON needs clang (libFuzzer is part of clang), but the C++ compiler is "
    "${CMAKE_CXX_COMPILER_ID} (${CMAKE_CXX_COMPILER}). Install 'clang' and 'libclang-rt-14-dev' "
    "(apt-get install clang libclang-rt-14-dev) and configure a fresh build directory with "
    "-DCMAKE_CXX_COMPILER=clang++-14 (or CXX=clang++-14), e.g. scripts/ci_fuzz.sh.")
endif()

include(CheckCXXSourceCompiles)
set(CMAKE_REQUIRED_FLAGS "-fsanitize=fuzzer,address,undefined")
set(CMAKE_REQUIRED_LINK_OPTIONS "-fsanitize=fuzzer,address,undefined")
check_cxx_source_compiles([[
#include <cstddef>
#include <cstdint>
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t*, std::size_t) { return 0; }
]] PNEUMA_HAVE_LIBFUZZER)
unset(CMAKE_REQUIRED_FLAGS)
unset(CMAKE_REQUIRED_LINK_OPTIONS)
if(NOT PNEUMA_HAVE_LIBFUZZER)
  message(FATAL_ERROR
    "PNEUMA_FUZZ=ON: ${CMAKE_CXX_COMPILER} cannot link -fsanitize=fuzzer,address,undefined. "
    "Install the sanitizer and libFuzzer runtimes: apt-get install libclang-rt-14-dev")
endif()

add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                    -fno-omit-frame-pointer)
add_link_options(-fsanitize=address,undefined)
