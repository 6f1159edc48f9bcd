#pragma once
// The logs a fit works on: each with its experiment kind and a time split
// into a training head and a held-out tail, plus the prediction windows the
// multi-step fits and the validation share.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pneuma/runners/sysid/excitation.h"
#include "pneuma/runners/sysid/log_csv.h"

namespace pneuma::sysid {

struct FitLog {
  SysidLog log;
  ExcitationKind kind = ExcitationKind::kRandom;
  bool kind_given = false;    ///< kind named by the user rather than classified
  std::size_t train_end = 0;  ///< rows [0, train_end) train the fit; [train_end, size) are held out
  std::size_t size() const { return log.size(); }
  bool has_holdout() const { return train_end < log.size(); }
};

/// Wraps the logs: kind from `kinds[i]` when given, else ClassifyLog; the last
/// `holdout` fraction of each log (rounded to rows) is held out. Throws
/// std::invalid_argument for holdout outside [0, 0.9], or when a training part
/// would have fewer than kMinLogRows rows (naming the log).
std::vector<FitLog> PrepareFitLogs(std::vector<SysidLog> logs, const std::vector<std::optional<ExcitationKind>>& kinds,
                                   double holdout);

/// One multi-step prediction window: from the measured p[start], `steps` steps.
struct Window {
  const SysidLog* log = nullptr;
  std::size_t start = 0;
  int steps = 0;
};

/// Windows of `horizon_steps` steps every `stride` rows over the contiguous
/// runs of rows [begin, end) of log (none spans a gap).
void AppendWindows(const SysidLog& log, std::size_t begin, std::size_t end, int horizon_steps, int stride,
                   std::vector<Window>& out);

/// What one least-squares stage of a fit found, for the summary and the report.
struct FitStage {
  std::string name;                ///< e.g. "steady-state s(u) on the sweep"
  std::vector<std::string> names;  ///< parameter names, in the order of values
  Eigen::VectorXd values;          ///< at the optimum
  Eigen::VectorXd std_error;       ///< nominal 1-sigma (validation.h EstimateUncertainty)
  std::vector<bool> at_bound;
  std::size_t residuals = 0;
  double rms_kpa = 0;              ///< residual RMS (kPa for pressure residuals; see `residual_unit`)
  std::string residual_unit = "kPa";
  double initial_rms = 0;
  int iterations = 0;
  std::string status;              ///< Ipopt's
  bool converged = false;
};

/// Empty when a stage's solve succeeded (Ipopt's Solve_Succeeded or
/// Solved_To_Acceptable_Level) and ended no worse than its start, else one
/// line naming the stage, its status and its RMS against the start's.
std::string ExplainStageFailure(const std::string& stage, bool converged, const std::string& status, double rms,
                                double initial_rms, const std::string& unit);
std::string ExplainStageFailure(const FitStage& stage);

/// The log as a model with an input delay of `ticks` samples sees it: row k
/// carries the command of row k - ticks (the first `ticks` rows are dropped).
/// A plant that responds one sample late (valve spool lag, tube transport,
/// sensor filtering) is then fitted without a bias in its valve constants.
SysidLog DelayCommand(const SysidLog& log, int ticks);

/// Relative spread of the volume over rows [begin, end): (max - min) / mean.
double VolumeSpread(const SysidLog& log, std::size_t begin, std::size_t end);
/// max |v_dot| over rows [begin, end) [m^3/s].
double MaxVolumeRate(const SysidLog& log, std::size_t begin, std::size_t end);

}  // namespace pneuma::sysid
