// The data files behind the sysid report (reports/sysid_report.py reads them):
//   fit.json          summary: model, stages (parameters, 1-sigma, RMS), notes,
//                     per-log validation, headline errors, file names below
//   series_<i>.csv    per log, the held-out rows (all rows without holdout),
//                     at most kMaxSeriesRows: t,u,p_meas,p_one_step,p_open_loop,
//                     p_dot_meas,p_dot_pred [s, V, Pa, Pa/s]; empty = no value
//   errors.csv        model,error_kpa: open-loop error at the horizon end of
//                     every headline window, fitted and default constants
//   steady.csv        u,p,p_c,p_r of the sweep rows (decimated)
//   steady_curve.csv  u,p_fit,p_default: steady state at the mean supply
//   areas.csv         thinplate: stage-A areas u,a_c,a_out,log_std_c,log_std_out,used_c,used_out
//   area_curves.csv   thinplate: u,a_c_fit,a_out_fit,a_c_default,a_out_default
#include <fmt/format.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "pneuma/common/child_process.h"
#include "pneuma/models/chamber.h"
#include "pneuma/runners/sysid/params_output.h"
#include "pneuma/runners/sysid/sysid_run.h"

#ifndef PNEUMA_SOURCE_DIR
#define PNEUMA_SOURCE_DIR "."
#endif
#ifndef PNEUMA_INSTALL_DATADIR
#define PNEUMA_INSTALL_DATADIR "."
#endif

namespace pneuma::sysid {
namespace {

namespace fs = std::filesystem;
constexpr std::size_t kMaxSeriesRows = 20000;
constexpr std::size_t kMaxSteadyRows = 6000;

std::string Cell(double v) { return std::isfinite(v) ? fmt::format("{}", v) : std::string(); }

nlohmann::json ErrorsJson(const PredictionErrors& e) {
  return {{"horizon_s", e.horizon_s},         {"horizon_steps", e.horizon_steps},
          {"one_step_count", e.one_step_count}, {"windows", e.windows},
          {"one_step_rmse_kpa", e.one_step_rmse_kpa}, {"open_loop_rmse_kpa", e.open_loop_rmse_kpa},
          {"end_rmse_kpa", e.end_rmse_kpa},   {"open_loop_max_abs_kpa", e.open_loop_max_abs_kpa}};
}

nlohmann::json StageJson(const FitStage& st) {
  nlohmann::json j = {{"name", st.name},           {"residuals", st.residuals}, {"rms", st.rms_kpa},
                      {"initial_rms", st.initial_rms}, {"unit", st.residual_unit}, {"iterations", st.iterations},
                      {"status", st.status},       {"converged", st.converged}};
  nlohmann::json params = nlohmann::json::array();
  for (Eigen::Index i = 0; i < st.values.size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    params.push_back({{"name", st.names[k]},
                      {"value", st.values[i]},
                      {"std", st.std_error[i]},
                      {"at_bound", k < st.at_bound.size() && st.at_bound[k]}});
  }
  j["params"] = params;
  return j;
}

/// Steady state of the thin-plate chamber (v_dot = 0) by bisection of the net mass flow.
double ThinPlateSteady(const ThinPlateChamber& ch, double u, double p_c, double p_r) {
  ActuatorInputs in;
  in.p_c = p_c;
  in.p_r = p_r;
  double lo = p_r, hi = p_c;
  for (int i = 0; i < 80; ++i) {
    const double mid = 0.5 * (lo + hi);
    (ch.NetMassFlow(mid, u, in) > 0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::string Write(const std::string& dir, const std::string& name, const std::string& text) {
  WriteTextFile((fs::path(dir) / name).string(), text, /*force=*/true);  // the guard checked fit.json up front
  return name;
}

}  // namespace

const std::vector<std::string>& SysidReportFileNames() {
  static const std::vector<std::string> names = {"fit.json", "index.html", "report.md"};
  return names;
}

void WriteSysidReportData(const SysidOutcome& out, const SysidOptions& o, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("{}: cannot create the report directory: {}", dir, ec.message()));
  nlohmann::json j;
  j["model"] = SysidModelName(out.model);
  j["horizon_s"] = o.horizon_s;
  j["holdout"] = o.holdout;
  j["headline"] = ErrorsJson(out.headline);
  j["headline_default"] = ErrorsJson(out.headline_default);
  j["headline_on_training"] = out.headline_on_training;
  j["headline_logs"] = out.headline_logs;
  j["params_text"] = out.params_text;

  StepPredictor fitted, defaults;
  ThinPlateParams tp_default;
  if (out.thinplate) {
    fitted = ThinPlatePredictor(out.thinplate->params, out.thinplate->dead_volume);
    tp_default = out.thinplate->params;
    tp_default.valve = ValveParams{};
    tp_default.a_seal = o.thinplate.a_seal;
    defaults = ThinPlatePredictor(tp_default, o.thinplate.dead_volume);
  } else {
    fitted = ParametricPredictor(out.parametric->params);
    defaults = ParametricPredictor(ParametricParams{});
  }

  // Per-log series and validation.
  nlohmann::json logs = nlohmann::json::array();
  std::string errors = "model,error_kpa\n";
  double pc_sum = 0, pr_sum = 0;
  std::size_t pn = 0;
  std::string steady = "u,p,p_c,p_r\n";
  bool have_sweep = false;
  for (std::size_t i = 0; i < out.logs.size(); ++i) {
    const FitLog& f = out.logs[i];
    const LogValidation& v = out.validation[i];
    const std::size_t begin = f.has_holdout() ? f.train_end : 0;
    const std::size_t end = std::min(f.size(), begin + kMaxSeriesRows);
    const PredictionSeries s = MakePredictionSeries(fitted, f.log, begin, end, o.horizon_s);
    std::string csv = "t,u,p_meas,p_one_step,p_open_loop,p_dot_meas,p_dot_pred\n";
    for (std::size_t k = 0; k < s.t.size(); ++k)
      csv += fmt::format("{},{},{},{},{},{},{}\n", Cell(s.t[k]), Cell(s.u[k]), Cell(s.p_meas[k]), Cell(s.p_one_step[k]),
                         Cell(s.p_open_loop[k]), Cell(s.p_dot_meas[k]), Cell(s.p_dot_pred[k]));
    const std::string series = Write(dir, fmt::format("series_{}.csv", i), csv);
    logs.push_back({{"source", f.log.source},
                    {"kind", ExcitationKindName(f.kind)},
                    {"rows", f.size()},
                    {"train_rows", f.train_end},
                    {"series", series},
                    {"series_part", f.has_holdout() ? "held-out" : "all (no holdout)"},
                    {"train", ErrorsJson(v.train)},
                    {"heldout", ErrorsJson(v.heldout)},
                    {"heldout_default", ErrorsJson(v.heldout_default)}});
    if (v.in_headline) {
      const PredictionErrors& fe = out.headline_on_training ? v.train : v.heldout;
      const PredictionErrors& de = out.headline_on_training ? v.train_default : v.heldout_default;
      for (double x : fe.end_errors_kpa) errors += fmt::format("fitted,{}\n", x);
      for (double x : de.end_errors_kpa) errors += fmt::format("default,{}\n", x);
    }
    for (std::size_t k = 0; k < f.size(); ++k) {
      pc_sum += f.log.p_c[k];
      pr_sum += f.log.p_r[k];
      ++pn;
    }
    if (f.kind == ExcitationKind::kSweep) {
      have_sweep = true;
      const std::size_t step = std::max<std::size_t>(1, f.size() / kMaxSteadyRows);
      for (std::size_t k = 0; k < f.size(); k += step)
        steady += fmt::format("{},{},{},{}\n", f.log.u[k], f.log.p[k], f.log.p_c[k], f.log.p_r[k]);
    }
  }
  j["logs"] = logs;
  j["errors"] = Write(dir, "errors.csv", errors);

  // Steady-state curves at the mean supply.
  const double pc = pn ? pc_sum / static_cast<double>(pn) : 620e3, pr = pn ? pr_sum / static_cast<double>(pn) : 101325.0;
  std::string curve = "u,p_fit,p_default\n";
  if (out.thinplate) {
    const ThinPlateChamber fit_ch(out.thinplate->params), def_ch(tp_default);
    for (int i = -300; i <= 300; ++i) {
      const double u = i * 0.005;
      curve += fmt::format("{},{},{}\n", u, ThinPlateSteady(fit_ch, u, pc, pr), ThinPlateSteady(def_ch, u, pc, pr));
    }
  } else {
    for (int i = -300; i <= 300; ++i) {
      const double u = i * 0.005;
      curve += fmt::format("{},{},{}\n", u, SteadyPressure(out.parametric->params, u, pc, pr),
                           SteadyPressure(ParametricParams{}, u, pc, pr));
    }
  }
  j["steady_curve"] = Write(dir, "steady_curve.csv", curve);
  j["steady"] = have_sweep ? nlohmann::json(Write(dir, "steady.csv", steady)) : nlohmann::json(nullptr);
  j["mean_p_c"] = pc;
  j["mean_p_r"] = pr;

  nlohmann::json stages = nlohmann::json::array();
  nlohmann::json notes = nlohmann::json::array();
  if (out.thinplate) {
    const ThinPlateFit& t = *out.thinplate;
    std::string areas = "u,a_c,a_out,log_std_c,log_std_out,used_c,used_out\n";
    for (const AreaEstimate& a : t.areas)
      areas += fmt::format("{},{},{},{},{},{},{}\n", a.u, a.a_c, a.a_out, a.log_std_c, a.log_std_out, a.used_c ? 1 : 0,
                           a.used_out ? 1 : 0);
    j["areas"] = Write(dir, "areas.csv", areas);
    std::string ac = "u,a_c_fit,a_out_fit,a_c_default,a_out_default\n";
    for (int i = -600; i <= 600; ++i) {
      const double u = i * 0.005;
      ac += fmt::format("{},{},{},{},{}\n", u, SupplyArea(t.params.valve, u), ExhaustArea(t.params.valve, u) + t.params.a_seal,
                        SupplyArea(tp_default.valve, u), ExhaustArea(tp_default.valve, u) + tp_default.a_seal);
    }
    j["area_curves"] = Write(dir, "area_curves.csv", ac);
    for (const FitStage& st : t.stages) stages.push_back(StageJson(st));
    for (const auto& n : t.notes) notes.push_back(n);
    j["params"] = {{"a_max", t.params.valve.a_max}, {"a_leak", t.params.valve.a_leak}, {"b", t.params.valve.b},
                   {"k", t.params.valve.k},         {"u0", t.params.valve.u0},         {"a_seal", t.params.a_seal},
                   {"dead_volume_m3", t.dead_volume}, {"dead_volume_fitted", t.dead_volume_fitted},
                   {"logged_volume_m3", t.logged_volume}};
  } else {
    const ParametricFit& p = *out.parametric;
    for (const FitStage& st : p.stages) stages.push_back(StageJson(st));
    stages.push_back(StageJson(p.final_uncertainty));
    for (const auto& n : p.notes) notes.push_back(n);
    const ParametricParams& c = p.params;
    j["params"] = {{"c2", c.c2}, {"c3", c.c3}, {"c4", c.c4}, {"c5", c.c5}, {"c6", c.c6},
                   {"c7", c.c7}, {"c8", c.c8}, {"c9", c.c9}, {"cg", c.cg}};
    j["areas"] = nullptr;
    j["area_curves"] = nullptr;
  }
  j["stages"] = stages;
  j["notes"] = notes;
  Write(dir, "fit.json", j.dump(2) + "\n");
}

std::string RunSysidReportScript(const std::string& dir) {
  std::string script;
  if (const char* env = std::getenv("PNEUMA_REPORTS_DIR")) {
    script = std::string(env) + "/sysid_report.py";
  } else {
    script = std::string(PNEUMA_SOURCE_DIR) + "/reports/sysid_report.py";
    if (!fs::exists(script)) script = std::string(PNEUMA_INSTALL_DATADIR) + "/reports/sysid_report.py";
  }
  if (!fs::exists(script))
    throw std::runtime_error(fmt::format("sysid report script not found at {} (set PNEUMA_REPORTS_DIR)", script));
  // A child that dies with pneuma and gets its SIGINT / SIGTERM (common/child_process.h).
  ChildProcess child({"/usr/bin/python3", script, dir}, ChildOptions{true, ""});
  if (const int status = child.Wait(); status != 0)
    throw std::runtime_error(fmt::format("sysid report into {} failed ({})", dir, DescribeWaitStatus(status)));
  return (fs::path(dir) / "index.html").string();
}

}  // namespace pneuma::sysid
