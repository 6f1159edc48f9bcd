#pragma once
// Desired trajectories (docs/problem-files.md), seeded and reproducible:
// each is a pure function of time, so a receding horizon just asks for later t.
#include <cstdint>
#include <memory>
#include <vector>

namespace pneuma {

class Reference {
 public:
  virtual ~Reference() = default;
  /// Desired value at time t [s], in the unit the reference was built with.
  virtual double At(double t) const = 0;
};

/// offset + amplitude * sin(2 pi freq t + phase).
std::shared_ptr<const Reference> MakeSine(double offset, double amplitude, double freq_hz, double phase_rad);
/// A new level uniform in [low, high] every `hold` seconds (seeded).
std::shared_ptr<const Reference> MakeSteps(double low, double high, double hold_s, uint64_t seed);
/// The steps signal through a critically damped 2nd-order low-pass at cutoff_hz.
std::shared_ptr<const Reference> MakeRandom(double low, double high, double hold_s, double cutoff_hz,
                                            uint64_t seed);
/// Level of the last breakpoint <= t; times ascending, the first 0.
std::shared_ptr<const Reference> MakeLevels(std::vector<double> times_s, std::vector<double> levels);
/// A sine whose offset and phase jump to new seeded values at random instants
/// (exponential gaps of mean `mean_interval_s`): the desired future changes at once.
std::shared_ptr<const Reference> MakeJump(double low, double high, double amplitude, double freq_hz,
                                          double mean_interval_s, uint64_t seed);
/// A constant.
std::shared_ptr<const Reference> MakeConstant(double value);

/// Counter-based uniform draw in [0, 1): the same (seed, index) always gives the same number.
double SeededUniform(uint64_t seed, uint64_t index);

}  // namespace pneuma
