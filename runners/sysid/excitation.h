#pragma once
// Identification experiments: the command sequences `pneuma excite` plays
// (and the tests simulate), and the classification of a log by its command.
//
// - steps: for each level (shuffled, seeded) first full vent (u_min) for
//   reset_s, then the level for hold_s; then full fill (u_max) for reset_s,
//   then the level again for hold_s. So every level is reached from both
//   extremes (p_r and p_c) on a volume-locked chamber (docs/physics.md
//   section 3), and each hold settles (the slowest 90 % time is ~0.6 s).
// - sweep: hold u_lo for settle_s, then sweep up to u_hi and back down,
//   slowly: rate_center [V/s] within |u| <= center_halfwidth, rising linearly
//   with |u| to rate_edge at the range ends. The steady state moves from p_r
//   to p_c within ~[-0.2, 0.2] V, so the centre is where the sweep must crawl.
// - random: piecewise-constant levels with random holds (uniform in
//   [hold_min_s, hold_max_s]); each level is uniform in +-amplitude, or with
//   probability wide_fraction in +-wide_amplitude; the result goes through a
//   2nd-order Butterworth low-pass at cutoff_hz (below the valve's ~125 Hz
//   bandwidth) and is clamped to [u_min, u_max].
#include <cstdint>
#include <string>
#include <vector>

#include "pneuma/runners/sysid/log_csv.h"

namespace pneuma::sysid {

enum class ExcitationKind { kSteps, kSweep, kRandom };

/// "steps", "sweep", "random".
const char* ExcitationKindName(ExcitationKind kind);
/// Inverse of ExcitationKindName; throws std::invalid_argument listing the names.
ExcitationKind ParseExcitationKind(const std::string& name);

struct StepsPlan {
  /// Levels [V]; default: dense near 0 where the valve acts, out to +-2 V.
  std::vector<double> levels = {0.0,  0.05,  -0.05, 0.1, -0.1, 0.15, -0.15, 0.2,  -0.2, 0.3,  -0.3, 0.4, -0.4,
                                0.5,  -0.5,  0.6,   -0.6, 0.8, -0.8, 1.0,   -1.0, 1.5,  -1.5, 2.0, -2.0};
  double hold_s = 1.5;   ///< hold at each level [s]
  double reset_s = 0.3;  ///< full vent / full fill before each level [s]
  bool shuffle = true;   ///< seeded random level order (a time-split holdout then samples levels)
};

struct SweepPlan {
  double settle_s = 1.0;          ///< hold at u_lo first [s]
  double rate_center = 0.01;      ///< sweep speed near u = 0 [V/s]
  double rate_edge = 0.5;         ///< sweep speed at the range ends [V/s]
  double center_halfwidth = 0.3;  ///< |u| up to which the speed is rate_center [V]
};

struct RandomPlan {
  double duration_s = 60.0;     ///< [s]
  double cutoff_hz = 30.0;      ///< low-pass corner [Hz]
  double amplitude = 0.5;       ///< levels uniform in +-amplitude [V] ...
  double wide_amplitude = 2.0;  ///< ... or, with probability wide_fraction, in +-wide_amplitude [V]
  double wide_fraction = 0.25;
  double hold_min_s = 0.02;     ///< [s]
  double hold_max_s = 0.5;      ///< [s]
};

struct ExcitationSettings {
  ExcitationKind kind = ExcitationKind::kSteps;
  double u_min = -5.0;  ///< low end of the command range (full vent) [V]
  double u_max = 5.0;   ///< high end (full fill) [V]
  std::uint64_t seed = 1;
  StepsPlan steps;
  SweepPlan sweep;
  RandomPlan random;
  /// Empty when usable, else what is wrong.
  std::string Explain() const;
};

/// The command for each tick at rate_hz [Hz]: element k applies from
/// t = k / rate_hz for one tick. Throws std::invalid_argument when
/// settings.Explain() is not empty or rate_hz is not positive.
std::vector<double> MakeExcitation(const ExcitationSettings& settings, double rate_hz);

/// Which experiment a log's command looks like: steps (u changes at fewer than
/// 2 % of the samples), sweep (u changes at most samples, but its direction
/// reverses rarely), else random.
ExcitationKind ClassifyLog(const SysidLog& log);

}  // namespace pneuma::sysid
