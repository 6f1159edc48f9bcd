// Problem files (problems/problem_file.h): any text either loads or fails
// with ProblemFileError. A file that loads must also build into a valid
// Problem with finite samples (the loader is the only gate before `pneuma
// solve` builds it) and write itself out (ProblemConfigToYaml, what studies
// hash and sweeps edit) as a file that loads back to the same text.
#include <cmath>
#include <exception>
#include <string>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/problem_file.h"
#include "tests/fuzz/fuzz_targets.h"

namespace pneuma::fuzz {
namespace {

// Relative params_file names resolve here and find nothing: a fuzz input
// never reads the files of whatever directory the fuzzer runs in.
constexpr const char* kNoDir = "/nonexistent/pneuma-fuzz";

bool Finite(const Eigen::VectorXd& v) { return v.allFinite(); }

void CheckBuilt(const Problem& p) {
  FuzzCheck(p.Explain().empty(), "a loaded problem builds into a valid Problem");
  FuzzCheck(Finite(p.x0) && Finite(p.u_min) && Finite(p.u_max) && std::isfinite(p.dt) && std::isfinite(p.t0),
            "x0, bounds, dt and t0 are finite");
  for (const double r : p.ref) FuzzCheck(std::isfinite(r), "every reference sample is finite");
  for (const ActuatorInputs& e : p.exo)
    FuzzCheck(std::isfinite(e.v) && std::isfinite(e.v_dot) && std::isfinite(e.p_c) && std::isfinite(e.p_r),
              "every exogenous sample is finite");
}

}  // namespace

int FuzzProblemYaml(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  ProblemConfig config;
  try {
    config = ParseProblemYaml(text, "fuzz.yaml", kNoDir);
  } catch (const ProblemFileError&) {
    return 0;  // rejected with the loader's own, explained error
  }
  FuzzCheck(config.Explain().empty(), "a loaded problem passes ProblemConfig::Explain");
  try {
    // A hand builds the same block code per actuator; two actuators cover
    // it (sine and random) at a fraction of the cost of 40 (the loader caps
    // N * n_act itself, so the size is not what is tested here).
    ProblemConfig build = config;
    if (build.hand && build.hand_config.n_act > 2) build.hand_config.n_act = 2;
    CheckBuilt(BuildProblem(build));
  } catch (const std::exception& e) {
    FuzzCheck(false, (std::string("a loaded problem builds without throwing: ") + e.what()).c_str());
  }
  const std::string yaml = ProblemConfigToYaml(config);
  try {
    const ProblemConfig again = ParseProblemYaml(yaml, "round-trip.yaml", kNoDir);
    FuzzCheck(ProblemConfigToYaml(again) == yaml, "ProblemConfigToYaml reads back to the same text");
  } catch (const ProblemFileError& e) {
    FuzzCheck(false, (std::string("ProblemConfigToYaml's output loads: ") + e.what()).c_str());
  }
  return 0;
}

}  // namespace pneuma::fuzz
