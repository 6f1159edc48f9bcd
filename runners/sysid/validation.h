#pragma once
// How well a fitted model predicts a log, and how well its parameters are known.
//
// Prediction errors (kPa), on rows [begin, end) of a log:
// - one-step: from the measured p[k], predict p[k+1] under row k's inputs;
//   RMSE over every contiguous step;
// - open-loop over a horizon of H = round(horizon_s / median interval) steps
//   (200 ms: the MPC horizon): from the measured p[k], roll the model H steps
//   under the logged inputs without looking at the measurements; errors at
//   steps 1..H of every window starting at k = begin, begin + stride, ... that
//   fits in a contiguous run. `open_loop_rmse_kpa` is the RMSE over all those
//   points (the quantity the parametric fit minimises), `end_rmse_kpa` the
//   RMSE at step H alone.
// Both include the sensor noise of the measurement compared against.
#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "pneuma/runners/sysid/log_csv.h"

namespace pneuma::sysid {

/// The model's one-step map: p[k+1] from the estimate p at row k, using the
/// log's inputs of row k (u, v, v_dot, p_c, p_r) and dt = t[k+1] - t[k].
using StepPredictor = std::function<double(const SysidLog& log, std::size_t k, double p)>;

struct PredictionErrors {
  double horizon_s = 0.2;
  int horizon_steps = 0;
  std::size_t one_step_count = 0;
  std::size_t windows = 0;
  std::size_t open_loop_count = 0;  ///< points: windows * horizon_steps
  double one_step_sse = 0, open_loop_sse = 0, end_sse = 0;  ///< sums of squares [kPa^2]
  double one_step_rmse_kpa = 0;
  double open_loop_rmse_kpa = 0;
  double end_rmse_kpa = 0;
  double open_loop_max_abs_kpa = 0;
  /// Error at the horizon end of each window [kPa], for the histogram.
  std::vector<double> end_errors_kpa;

  /// Adds another log's errors (RMSEs recomputed from the sums).
  void Merge(const PredictionErrors& other);
  void Finish();  ///< RMSEs from the sums
};

/// Errors of `step` on rows [begin, end) of log. stride >= 1.
PredictionErrors EvaluatePredictions(const StepPredictor& step, const SysidLog& log, std::size_t begin,
                                     std::size_t end, double horizon_s, int stride = 1);

/// Series for the report figures, rows [begin, end): the measured p and the
/// one-step prediction, an open-loop prediction restarted from the
/// measurement every H steps, and the pressure rates (p[k+1] - p[k]) / dt
/// measured and as the model predicts from the measured p[k]. NaN where a
/// row has no contiguous successor.
struct PredictionSeries {
  std::vector<double> t, u, p_meas, p_one_step, p_open_loop, p_dot_meas, p_dot_pred;  ///< [s], [V], [Pa], [Pa/s]
};
PredictionSeries MakePredictionSeries(const StepPredictor& step, const SysidLog& log, std::size_t begin,
                                      std::size_t end, double horizon_s);

/// Contiguous runs [first, last] of rows (every step first..last-1 contiguous) within [begin, end).
std::vector<std::pair<std::size_t, std::size_t>> ContiguousRuns(const SysidLog& log, std::size_t begin, std::size_t end);

/// The horizon in steps for this log: max(1, round(horizon_s / median interval)).
int HorizonSteps(const SysidLog& log, double horizon_s);

/// Nominal parameter uncertainty at a least-squares optimum: covariance
/// sigma^2 (J^T J)^-1 with sigma^2 = ||r||^2 / (m - n). Directions the data do
/// not determine (eigenvalues below 1e-12 of the largest) get a huge variance
/// instead of a pseudo-inverse's misleading zero. This assumes independent
/// residuals; overlapping prediction windows share noise, so read it as a
/// lower bound on the true uncertainty.
struct ParameterUncertainty {
  Eigen::MatrixXd covariance;
  Eigen::VectorXd std_error;
  double sigma = 0;  ///< residual standard deviation (the residuals' unit)
};
ParameterUncertainty EstimateUncertainty(const Eigen::MatrixXd& jacobian, const Eigen::VectorXd& residuals);

}  // namespace pneuma::sysid
