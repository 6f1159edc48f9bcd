#pragma once
// `pneuma sysid` as a library call: read and check the logs, fit, validate on
// the held-out tails, write the params file and (optionally) the report.
//
// Validation: the one-step and 200 ms open-loop RMSE (validation.h) of the
// fitted model on the held-out tail of each log, and of the default constants
// (spec values) on the same rows for comparison. The headline figures merge
// the random logs for the parametric model (the data it is fitted to; its
// sweep logs are used whole by the static stage, so they have no held-out
// rows) and every log for the thin-plate model. With --holdout 0 the figures
// are on the training data and say so.
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "pneuma/runners/sysid/fit_data.h"
#include "pneuma/runners/sysid/fit_parametric.h"
#include "pneuma/runners/sysid/fit_thinplate.h"
#include "pneuma/runners/sysid/validation.h"

namespace pneuma::sysid {

enum class SysidModel { kThinPlate, kParametric };
const char* SysidModelName(SysidModel model);      ///< "thinplate", "parametric"
SysidModel ParseSysidModel(const std::string& name);  ///< throws std::invalid_argument

struct SysidOptions {
  bool force = false;  ///< --out and the report files may replace regular files
  /// Log files; "steps:FILE", "sweep:FILE", "random:FILE" name the experiment
  /// kind instead of classifying the command (log_csv.h, excitation.h).
  std::vector<std::string> logs;
  SysidModel model = SysidModel::kParametric;
  double holdout = 0.3;       ///< held-out tail fraction of every log [0, 0.9]
  double horizon_s = 0.2;     ///< open-loop horizon of the fits and the validation [s]
  int validation_stride = 1;  ///< window spacing of the validation [rows]
  /// Command delay of the model [samples] (fit_data.h DelayCommand); with
  /// auto_input_delay, the delay in 0..max_auto_delay whose quick fit (no
  /// refinement) predicts its training data best over the horizon.
  int input_delay_ticks = 0;
  bool auto_input_delay = false;
  int max_auto_delay = 3;
  std::string out;            ///< params file (empty: not written)
  std::string report_dir;     ///< report data + figures here (empty: none)
  bool run_report_script = true;  ///< with report_dir: run reports/sysid_report.py
  ThinPlateFitSettings thinplate;
  ParametricFitSettings parametric;
};

/// Per log: how the fit used it and how well the model predicts it.
struct LogValidation {
  std::string source;
  ExcitationKind kind = ExcitationKind::kRandom;
  std::size_t rows = 0, train_rows = 0;
  PredictionErrors train;              ///< fitted model on the training rows
  PredictionErrors heldout;            ///< fitted model on the held-out rows
  PredictionErrors heldout_default;    ///< default constants on the held-out rows
  PredictionErrors train_default;      ///< default constants on the training rows (headline logs without holdout)
  bool in_headline = false;            ///< merged into SysidOutcome::headline
};

struct SysidOutcome {
  SysidModel model = SysidModel::kParametric;
  std::vector<FitLog> logs;
  std::optional<ThinPlateFit> thinplate;
  std::optional<ParametricFit> parametric;
  std::vector<LogValidation> validation;
  PredictionErrors headline;          ///< merged over the validation logs (see the file comment)
  PredictionErrors headline_default;  ///< the default constants on the same rows
  bool headline_on_training = false;  ///< no held-out rows: the figures are on training data
  std::string headline_logs;          ///< which logs the headline merges
  int input_delay_ticks = 0;          ///< the delay used
  std::vector<std::pair<int, double>> delay_scores;  ///< auto: (ticks, training open-loop RMSE [kPa])
  std::string params_text;            ///< what was (or would be) written to --out
  std::string report_index;           ///< index.html when the script ran
};

/// A fit whose least-squares stage failed (Ipopt status or no improvement on
/// its start); nothing was written.
struct SysidFitError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Reads each log (LogError on a bad one), fits, validates, writes. Throws
/// std::invalid_argument / LogError / std::runtime_error with a message that
/// names the file or option at fault, and SysidFitError (one line naming the
/// stage and Ipopt's status) when the fit fails: then no file is written.
SysidOutcome RunSysid(const SysidOptions& options);

/// Human-readable summary (parameters, uncertainty, residuals, RMSEs, notes).
std::string FormatSysidSummary(const SysidOutcome& outcome);

/// Splits "kind:FILE" (kind steps | sweep | random) when FILE is not itself
/// an existing path with that prefix.
std::pair<std::optional<ExcitationKind>, std::string> ParseLogArgument(const std::string& arg);

/// Writes DIR/fit.json and the CSV series the report script reads.
void WriteSysidReportData(const SysidOutcome& outcome, const SysidOptions& options, const std::string& dir);

/// Runs /usr/bin/python3 reports/sysid_report.py DIR; returns DIR/index.html.
/// Throws std::runtime_error when the script is missing or fails.
std::string RunSysidReportScript(const std::string& dir);
/// The files of a sysid report that --force guards (fit.json, index.html, report.md).
const std::vector<std::string>& SysidReportFileNames();

}  // namespace pneuma::sysid
