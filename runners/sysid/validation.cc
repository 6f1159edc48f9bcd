#include "pneuma/runners/sysid/validation.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

namespace pneuma::sysid {

void PredictionErrors::Merge(const PredictionErrors& o) {
  horizon_s = o.horizon_s;
  horizon_steps = std::max(horizon_steps, o.horizon_steps);
  one_step_count += o.one_step_count;
  windows += o.windows;
  open_loop_count += o.open_loop_count;
  one_step_sse += o.one_step_sse;
  open_loop_sse += o.open_loop_sse;
  end_sse += o.end_sse;
  open_loop_max_abs_kpa = std::max(open_loop_max_abs_kpa, o.open_loop_max_abs_kpa);
  end_errors_kpa.insert(end_errors_kpa.end(), o.end_errors_kpa.begin(), o.end_errors_kpa.end());
  Finish();
}

void PredictionErrors::Finish() {
  const auto rms = [](double sse, std::size_t n) { return n ? std::sqrt(sse / static_cast<double>(n)) : 0.0; };
  one_step_rmse_kpa = rms(one_step_sse, one_step_count);
  open_loop_rmse_kpa = rms(open_loop_sse, open_loop_count);
  end_rmse_kpa = rms(end_sse, windows);
}

std::vector<std::pair<std::size_t, std::size_t>> ContiguousRuns(const SysidLog& log, std::size_t begin,
                                                                std::size_t end) {
  std::vector<std::pair<std::size_t, std::size_t>> runs;
  end = std::min(end, log.size());
  if (begin >= end) return runs;
  const double med = log.MedianInterval();
  std::size_t first = begin;
  for (std::size_t k = begin; k + 1 < end; ++k) {
    if (!log.Contiguous(k, med)) {
      runs.emplace_back(first, k);
      first = k + 1;
    }
  }
  runs.emplace_back(first, end - 1);
  return runs;
}

int HorizonSteps(const SysidLog& log, double horizon_s) {
  const double med = log.MedianInterval();
  if (!(med > 0)) return 1;
  return std::max(1, static_cast<int>(std::lround(horizon_s / med)));
}

PredictionErrors EvaluatePredictions(const StepPredictor& step, const SysidLog& log, std::size_t begin,
                                     std::size_t end, double horizon_s, int stride) {
  PredictionErrors e;
  e.horizon_s = horizon_s;
  const int H = HorizonSteps(log, horizon_s);
  e.horizon_steps = H;
  stride = std::max(1, stride);
  for (const auto& [first, last] : ContiguousRuns(log, begin, end)) {
    for (std::size_t k = first; k < last; ++k) {
      const double err = (step(log, k, log.p[k]) - log.p[k + 1]) * 1e-3;
      e.one_step_sse += err * err;
      ++e.one_step_count;
    }
    for (std::size_t k = first; k + static_cast<std::size_t>(H) <= last; k += static_cast<std::size_t>(stride)) {
      double p = log.p[k];
      for (int j = 0; j < H; ++j) {
        p = step(log, k + j, p);
        const double err = (p - log.p[k + j + 1]) * 1e-3;
        e.open_loop_sse += err * err;
        e.open_loop_max_abs_kpa = std::max(e.open_loop_max_abs_kpa, std::isfinite(err) ? std::abs(err) : 1e300);
        if (j + 1 == H) {
          e.end_sse += err * err;
          e.end_errors_kpa.push_back(err);
        }
      }
      ++e.windows;
      e.open_loop_count += static_cast<std::size_t>(H);
    }
  }
  e.Finish();
  return e;
}

PredictionSeries MakePredictionSeries(const StepPredictor& step, const SysidLog& log, std::size_t begin,
                                      std::size_t end, double horizon_s) {
  PredictionSeries s;
  end = std::min(end, log.size());
  const int H = HorizonSteps(log, horizon_s);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::size_t n = end > begin ? end - begin : 0;
  for (auto* v : {&s.t, &s.u, &s.p_meas, &s.p_one_step, &s.p_open_loop, &s.p_dot_meas, &s.p_dot_pred}) v->assign(n, nan);
  for (std::size_t k = begin; k < end; ++k) {
    s.t[k - begin] = log.t[k];
    s.u[k - begin] = log.u[k];
    s.p_meas[k - begin] = log.p[k];
  }
  for (const auto& [first, last] : ContiguousRuns(log, begin, end)) {
    double p_ol = log.p[first];
    s.p_open_loop[first - begin] = p_ol;
    for (std::size_t k = first; k < last; ++k) {
      const double dt = log.t[k + 1] - log.t[k];
      const double one = step(log, k, log.p[k]);
      s.p_one_step[k + 1 - begin] = one;
      s.p_dot_meas[k - begin] = (log.p[k + 1] - log.p[k]) / dt;
      s.p_dot_pred[k - begin] = (one - log.p[k]) / dt;
      if ((k - first) % static_cast<std::size_t>(H) == 0) p_ol = log.p[k];  // restart from the measurement
      p_ol = step(log, k, p_ol);
      s.p_open_loop[k + 1 - begin] = p_ol;
    }
  }
  return s;
}

ParameterUncertainty EstimateUncertainty(const Eigen::MatrixXd& J, const Eigen::VectorXd& r) {
  ParameterUncertainty u;
  const Eigen::Index m = J.rows(), n = J.cols();
  u.covariance = Eigen::MatrixXd::Zero(n, n);
  u.std_error = Eigen::VectorXd::Zero(n);
  if (n == 0) return u;
  const double dof = static_cast<double>(std::max<Eigen::Index>(1, m - n));
  u.sigma = std::sqrt(r.squaredNorm() / dof);
  const Eigen::MatrixXd JtJ = J.transpose() * J;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(JtJ);
  const Eigen::VectorXd& lam = eig.eigenvalues();
  const double floor = std::max(lam.maxCoeff(), 1e-300) * 1e-12;
  Eigen::VectorXd inv(n);
  for (Eigen::Index i = 0; i < n; ++i) inv[i] = 1.0 / std::max(lam[i], floor);
  u.covariance = u.sigma * u.sigma * eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
  for (Eigen::Index i = 0; i < n; ++i) u.std_error[i] = std::sqrt(std::max(0.0, u.covariance(i, i)));
  return u;
}

}  // namespace pneuma::sysid
