#pragma once
// The adapt log (`pneuma mpc --adapt-log FILE`, docs/adaptation.md "The
// adapt log"): CSV, one row per decision, and what `pneuma sysid
// --from-adapt-log` reads back from it. Written while the run goes on, to
// FILE.partial (each row appended and flushed as it is decided, so a killed
// run leaves every decision so far), and moved to FILE at the clean end.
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
#include <cstddef>
#include <string>
#include <vector>

#include "pneuma/common/output_file.h"
#include "pneuma/runners/adapt/adaptation.h"

namespace pneuma {

/// The header line, newline included.
std::string AdaptLogHeaderLine();
/// One row, newline included: the one formatter of the log, which
/// AdaptLogCsv and AdaptLogWriter share.
std::string AdaptLogRow(const AdaptCandidate& c);
/// The whole log text (header and rows).
std::string AdaptLogCsv(const std::vector<AdaptCandidate>& rows);

/// The log of a running adaptation: PATH.partial while the run goes on,
/// moved to PATH by Commit; at every moment the partial file is a valid log
/// of the decisions so far (what a SIGKILL leaves). Appended to from the
/// adaptation thread (SCHED_IDLE, not the reply path: formatting and a write
/// there delay neither the replies nor the planner).
class AdaptLogWriter {
 public:
  /// Checks PATH as an output (std::invalid_argument: it exists without
  /// force, or its folder does not), then creates PATH.partial (refused when
  /// an earlier run left one, unless force) and writes the header to it.
  /// Throws std::runtime_error naming the file when it cannot.
  AdaptLogWriter(const std::string& path, bool force);
  /// Appends the row and flushes it: one write(2) of one whole row. A
  /// failed write does not throw (the adaptation thread carries on): it
  /// warns on stderr once, naming the file, and Commit reports it.
  void Append(const AdaptCandidate& c);
  /// Moves PATH.partial to PATH (common/output_file.h). Throws
  /// std::runtime_error naming the path and the reason, a failed Append's too.
  void Commit();
  std::size_t rows() const { return rows_; }

 private:
  OutputFile file_;
  std::string line_;
  std::size_t rows_ = 0;
  bool warned_ = false;
};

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
