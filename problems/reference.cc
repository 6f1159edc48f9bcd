#include "pneuma/problems/reference.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace pneuma {
namespace {

constexpr double kTwoPi = 6.283185307179586;
// Long enough for any study or MPC run here; past it the last segment holds.
constexpr double kPrecomputedSpan = 4.0 * 3600.0;
// Node times t0 + k*dt computed along different paths (a receding horizon
// adds dt to t0 each step) differ by a few ulps; a breakpoint within 0.1 ns counts
// as reached so every path lands in the same segment.
constexpr double kTimeSnap = 1e-10;

uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

class Sine final : public Reference {
 public:
  Sine(double o, double a, double f, double ph) : o_(o), a_(a), f_(f), ph_(ph) {}
  double At(double t) const override { return o_ + a_ * std::sin(kTwoPi * f_ * t + ph_); }

 private:
  double o_, a_, f_, ph_;
};

class Steps final : public Reference {
 public:
  Steps(double low, double high, double hold, uint64_t seed) : low_(low), high_(high), hold_(hold), seed_(seed) {}
  double At(double t) const override { return Level(Segment(t)); }
  uint64_t Segment(double t) const {
    // Clamped before the cast: an index past 2^63 (t0 = 1e300 s, or a hold of
    // 1e-300 s) would be undefined behaviour (corpus/problem_yaml/regress_ub_*);
    // that far out all times share one segment, so the level is constant.
    const double s = std::floor((t + kTimeSnap) / hold_);
    return s > 0 ? (s < 9.0e18 ? static_cast<uint64_t>(s) : uint64_t{9000000000000000000u}) : 0;
  }
  double Level(uint64_t i) const { return low_ + (high_ - low_) * SeededUniform(seed_, i); }
  double hold() const { return hold_; }

 private:
  double low_, high_, hold_;
  uint64_t seed_;
};

// Critically damped low-pass of a piecewise-constant input, integrated exactly
// segment by segment; the filter state at each segment start is precomputed.
class Random final : public Reference {
 public:
  Random(double low, double high, double hold, double cutoff, uint64_t seed)
      : steps_(low, high, hold, seed), wn_(kTwoPi * cutoff) {
    const size_t n = static_cast<size_t>(std::ceil(std::min(kPrecomputedSpan / hold, 1e6))) + 1;
    start_.resize(n);
    double y = steps_.Level(0), yd = 0;  // start at rest on the first level
    for (size_t i = 0; i < n; ++i) {
      start_[i] = {y, yd};
      Advance(steps_.Level(i), hold, y, yd);
    }
  }
  double At(double t) const override {
    size_t i = std::min<size_t>(steps_.Segment(t), start_.size() - 1);
    double y = start_[i][0], yd = start_[i][1];
    Advance(steps_.Level(i), std::max(0.0, t - i * steps_.hold()), y, yd);
    return y;
  }

 private:
  void Advance(double u, double tau, double& y, double& yd) const {
    const double e0 = y - u, a = e0, b = yd + wn_ * e0, ex = std::exp(-wn_ * tau);
    y = u + (a + b * tau) * ex;
    yd = (b - wn_ * (a + b * tau)) * ex;
  }
  Steps steps_;
  double wn_;
  std::vector<std::array<double, 2>> start_;
};

class Levels final : public Reference {
 public:
  Levels(std::vector<double> t, std::vector<double> v) : t_(std::move(t)), v_(std::move(v)) {
    if (t_.empty() || t_.size() != v_.size()) throw std::invalid_argument("levels: times and levels need equal, non-zero length");
    if (t_[0] != 0.0) throw std::invalid_argument("levels: the first breakpoint must be at t = 0");
    for (size_t i = 1; i < t_.size(); ++i)
      if (!(t_[i] > t_[i - 1])) throw std::invalid_argument("levels: times must be strictly ascending");
  }
  double At(double t) const override {
    auto it = std::upper_bound(t_.begin(), t_.end(), t + kTimeSnap);
    if (it == t_.begin()) return v_.front();
    return v_[static_cast<size_t>(it - t_.begin()) - 1];
  }

 private:
  std::vector<double> t_, v_;
};

class Jump final : public Reference {
 public:
  Jump(double low, double high, double amp, double freq, double mean_interval, uint64_t seed)
      : low_(low), high_(high), amp_(amp), freq_(freq), seed_(seed) {
    double t = 0;
    jumps_.push_back(0.0);
    for (uint64_t i = 1; t < kPrecomputedSpan && jumps_.size() < 1000000; ++i) {
      t += -mean_interval * std::log(1.0 - SeededUniform(seed ^ 0x5bd1e995ULL, i));
      jumps_.push_back(t);
    }
  }
  double At(double t) const override {
    auto it = std::upper_bound(jumps_.begin(), jumps_.end(), t + kTimeSnap);
    const uint64_t seg = it == jumps_.begin() ? 0 : static_cast<uint64_t>(it - jumps_.begin()) - 1;
    const double offset = low_ + amp_ + (high_ - low_ - 2 * amp_) * SeededUniform(seed_, 2 * seg);
    const double phase = kTwoPi * SeededUniform(seed_, 2 * seg + 1);
    return offset + amp_ * std::sin(kTwoPi * freq_ * t + phase);
  }

 private:
  double low_, high_, amp_, freq_;
  uint64_t seed_;
  std::vector<double> jumps_;
};

class Constant final : public Reference {
 public:
  explicit Constant(double v) : v_(v) {}
  double At(double) const override { return v_; }

 private:
  double v_;
};

}  // namespace

double SeededUniform(uint64_t seed, uint64_t index) {
  const uint64_t h = SplitMix64(SplitMix64(seed) ^ (index * 0xD1B54A32D192ED03ULL));
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

std::shared_ptr<const Reference> MakeSine(double offset, double amplitude, double freq_hz, double phase_rad) {
  return std::make_shared<Sine>(offset, amplitude, freq_hz, phase_rad);
}
std::shared_ptr<const Reference> MakeSteps(double low, double high, double hold_s, uint64_t seed) {
  if (!(hold_s > 0)) throw std::invalid_argument("steps: hold must be > 0 s");
  return std::make_shared<Steps>(low, high, hold_s, seed);
}
std::shared_ptr<const Reference> MakeRandom(double low, double high, double hold_s, double cutoff_hz,
                                            uint64_t seed) {
  if (!(hold_s > 0)) throw std::invalid_argument("random: hold must be > 0 s");
  if (!(cutoff_hz > 0)) throw std::invalid_argument("random: cutoff must be > 0 Hz");
  return std::make_shared<Random>(low, high, hold_s, cutoff_hz, seed);
}
std::shared_ptr<const Reference> MakeLevels(std::vector<double> times_s, std::vector<double> levels) {
  return std::make_shared<Levels>(std::move(times_s), std::move(levels));
}
std::shared_ptr<const Reference> MakeJump(double low, double high, double amplitude, double freq_hz,
                                          double mean_interval_s, uint64_t seed) {
  if (!(mean_interval_s > 0)) throw std::invalid_argument("jump: mean interval must be > 0 s");
  return std::make_shared<Jump>(low, high, amplitude, freq_hz, mean_interval_s, seed);
}
std::shared_ptr<const Reference> MakeConstant(double value) { return std::make_shared<Constant>(value); }

}  // namespace pneuma
