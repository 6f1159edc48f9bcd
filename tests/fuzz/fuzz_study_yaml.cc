// Study files (runners/study.h): any text either loads or fails with the
// loader's errors (std::invalid_argument naming the study file and key, or
// ProblemFileError for a problem it names). A study that loads must
// enumerate its entries (which builds every problem and applies every
// solver setting) and hash, without throwing.
#include <exception>
#include <stdexcept>
#include <string>

#include "pneuma/problems/problem_file.h"
#include "pneuma/runners/studies/study.h"
#include "tests/fuzz/fuzz_targets.h"

namespace pneuma::fuzz {
namespace {

constexpr const char* kNoDir = "/nonexistent/pneuma-fuzz";  // relative problem files find nothing

}  // namespace

int FuzzStudyYaml(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  StudySpec spec;
  try {
    spec = ParseStudyYaml(text, "fuzz-study.yaml", kNoDir);
  } catch (const ProblemFileError&) {
    return 0;
  } catch (const std::invalid_argument&) {
    return 0;
  }
  FuzzCheck(spec.repeat >= 1 && spec.repeat <= kMaxStudyRepeat, "a loaded study's repeat is within its cap");
  try {
    const auto entries = EnumerateEntries(spec);
    for (const auto& e : entries)
      FuzzCheck(e.problem >= 0 && static_cast<std::size_t>(e.problem) < spec.problems.size(), "entry names a problem");
    FuzzCheck(StudyHash(spec).size() == 16, "the study hash is 16 hex digits");
  } catch (const std::exception& e) {
    FuzzCheck(false, (std::string("a loaded study enumerates without throwing: ") + e.what()).c_str());
  }
  return 0;
}

}  // namespace pneuma::fuzz
