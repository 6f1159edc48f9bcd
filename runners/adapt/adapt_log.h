#pragma once
// The adapt log (`pneuma mpc --adapt-log FILE`, docs/adaptation.md "The
// adapt log"): CSV, one row per decision, and what `pneuma sysid
// --from-adapt-log` reads back from it.
//
//   t_s,actuator,outcome,c2,c3,c4,c5,c6,c7,c8,c9,cg,heldout_before_kpa,
//   heldout_after_kpa,tracking_before_kpa,tracking_after_kpa,condition,
//   condition_regularized,train_rows,heldout_rows,refit_ms,reason
//
// outcome: accepted (the constants were published), rejected (the candidate
// and why not), reverted (the constants restored; the tracking RMSE before /
// after the swap that was undone, and in the heldout columns the prediction
// error of the restored / undone constants on the samples since the swap),
// kept (as reverted, but the new constants predicted better, so they stay).
// Numbers not defined for a row are "nan"; reason is double-quoted.
#include <string>
#include <vector>

#include "pneuma/runners/adapt/adaptation.h"

namespace pneuma {

/// The whole log text (header and rows).
std::string AdaptLogCsv(const std::vector<AdaptCandidate>& rows);

/// Writes it whole or not at all (common/output_file.h); throws std::runtime_error naming the path.
void WriteAdaptLog(const std::string& path, const std::vector<AdaptCandidate>& rows, bool force);

/// What a log says actuator `actuator` ended with: the constants of its last
/// accepted or reverted row. Throws std::invalid_argument naming the file (and
/// line) for a malformed log, or when the actuator has no such row.
struct AdaptedFromLog {
  ParametricParams params;
  double t = 0;      ///< time of that row [s]
  int swaps = 0, reverts = 0;
};
AdaptedFromLog ReadAdaptedConstants(const std::string& path, int actuator);

}  // namespace pneuma
