#pragma once
// The fuzz targets' bodies as plain functions. libfuzzer_main.cc turns one
// of them into a libFuzzer executable (fuzz_*, PNEUMA_FUZZ=ON with clang);
// corpus_replay_test.cc runs every file of tests/fuzz/corpus/<name>/ through
// the same function in the normal build, so an input that once crashed
// stays fixed.
//
// A target returns 0 for every input. Rejections the parser is meant to make
// (its own error type, e.g. ProblemFileError) are caught inside; a bug shows
// as a crash, a sanitizer report, any other exception escaping, or a broken
// invariant (FuzzCheck aborts with a message).
#include <cstddef>
#include <cstdint>

namespace pneuma::fuzz {

/// Prints "fuzz invariant broken: what" and aborts when !ok.
void FuzzCheck(bool ok, const char* what);

int FuzzWire(const std::uint8_t* data, std::size_t size);          ///< wire protocol decoders + session
int FuzzProblemYaml(const std::uint8_t* data, std::size_t size);   ///< problem file loader (+ build, round trip)
int FuzzStudyYaml(const std::uint8_t* data, std::size_t size);     ///< study file loader (+ entries)
int FuzzLogCsv(const std::uint8_t* data, std::size_t size);        ///< identification log reader
int FuzzResultsJsonl(const std::uint8_t* data, std::size_t size);  ///< result file reader (+ its readers' accesses)

struct FuzzTarget {
  const char* name;  ///< fuzz_<name> executable, corpus/<name>/
  int (*run)(const std::uint8_t*, std::size_t);
};
inline constexpr FuzzTarget kFuzzTargets[] = {{"wire", FuzzWire},
                                              {"problem_yaml", FuzzProblemYaml},
                                              {"study_yaml", FuzzStudyYaml},
                                              {"log_csv", FuzzLogCsv},
                                              {"results_jsonl", FuzzResultsJsonl}};

}  // namespace pneuma::fuzz
