#include "pneuma/runners/sysid/fit_data.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pneuma/runners/sysid/validation.h"

namespace pneuma::sysid {

std::vector<FitLog> PrepareFitLogs(std::vector<SysidLog> logs, const std::vector<std::optional<ExcitationKind>>& kinds,
                                   double holdout) {
  if (!(holdout >= 0.0 && holdout <= 0.9))
    throw std::invalid_argument(fmt::format("--holdout must be in [0, 0.9], got {}", holdout));
  std::vector<FitLog> out;
  out.reserve(logs.size());
  for (std::size_t i = 0; i < logs.size(); ++i) {
    FitLog f;
    f.log = std::move(logs[i]);
    const bool given = i < kinds.size() && kinds[i].has_value();
    f.kind = given ? *kinds[i] : ClassifyLog(f.log);
    f.kind_given = given;
    const std::size_t n = f.log.size();
    const auto held = static_cast<std::size_t>(std::lround(holdout * static_cast<double>(n)));
    f.train_end = n - std::min(held, n);
    if (f.train_end < kMinLogRows)
      throw std::invalid_argument(fmt::format("{}: {} rows leave only {} for training with --holdout {} (need {})",
                                              f.log.source, n, f.train_end, holdout, kMinLogRows));
    out.push_back(std::move(f));
  }
  return out;
}

void AppendWindows(const SysidLog& log, std::size_t begin, std::size_t end, int horizon_steps, int stride,
                   std::vector<Window>& out) {
  const auto H = static_cast<std::size_t>(std::max(1, horizon_steps));
  const auto s = static_cast<std::size_t>(std::max(1, stride));
  for (const auto& [first, last] : ContiguousRuns(log, begin, end))
    for (std::size_t k = first; k + H <= last; k += s) out.push_back(Window{&log, k, static_cast<int>(H)});
}

std::string ExplainStageFailure(const std::string& stage, bool converged, const std::string& status, double rms,
                                double initial_rms, const std::string& unit) {
  if (!converged)
    return fmt::format("stage '{}' failed: Ipopt returned {} (RMS {:.4g} {}, start {:.4g})", stage, status, rms, unit,
                       initial_rms);
  // A relative slack: a start already at the optimum may end a rounding error above it.
  if (!(std::isfinite(rms) && rms <= initial_rms * (1.0 + 1e-9)))
    return fmt::format("stage '{}' failed: it did not improve on its start (RMS {:.4g} {}, start {:.4g}; Ipopt {})",
                       stage, rms, unit, initial_rms, status);
  return {};
}

std::string ExplainStageFailure(const FitStage& st) {
  return ExplainStageFailure(st.name, st.converged, st.status, st.rms_kpa, st.initial_rms, st.residual_unit);
}

SysidLog DelayCommand(const SysidLog& log, int ticks) {
  if (ticks <= 0) return log;
  const auto d = static_cast<std::size_t>(ticks);
  if (d >= log.size()) return log.Slice(0, 0);
  SysidLog out = log.Slice(d, log.size());
  for (std::size_t k = 0; k < out.size(); ++k) out.u[k] = log.u[k];
  return out;
}

double VolumeSpread(const SysidLog& log, std::size_t begin, std::size_t end) {
  end = std::min(end, log.size());
  if (begin >= end) return 0.0;
  double lo = log.v[begin], hi = lo, sum = 0;
  for (std::size_t k = begin; k < end; ++k) {
    lo = std::min(lo, log.v[k]);
    hi = std::max(hi, log.v[k]);
    sum += log.v[k];
  }
  return (hi - lo) / (sum / static_cast<double>(end - begin));
}

double MaxVolumeRate(const SysidLog& log, std::size_t begin, std::size_t end) {
  double m = 0;
  for (std::size_t k = begin; k < std::min(end, log.size()); ++k) m = std::max(m, std::abs(log.v_dot[k]));
  return m;
}

}  // namespace pneuma::sysid
