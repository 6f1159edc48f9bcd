#include "pneuma/common/staged_folder.h"
#include "pneuma/runners/sysid/sysid_run.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "pneuma/runners/sysid/params_output.h"

namespace pneuma::sysid {
namespace {

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

std::string StageLines(const FitStage& st, bool log_areas) {
  std::string s = fmt::format("{}: {} residuals, RMS {:.4g} {} (start {:.4g}), {} iterations, {}\n", st.name,
                              st.residuals, st.rms_kpa, st.residual_unit, st.initial_rms, st.iterations, st.status);
  for (Eigen::Index i = 0; i < st.values.size(); ++i) {
    const std::string& name = st.names[static_cast<std::size_t>(i)];
    const bool bound = static_cast<std::size_t>(i) < st.at_bound.size() && st.at_bound[static_cast<std::size_t>(i)];
    if (log_areas && name.rfind("ln ", 0) == 0) {
      s += fmt::format("    {:<10} = {:.6g} m^2  (+- {:.3g} %){}\n", name.substr(3), std::exp(st.values[i]),
                       100.0 * st.std_error[i], bound ? "  [at a bound]" : "");
    } else {
      s += fmt::format("    {:<10} = {:.6g}  (+- {:.3g}){}\n", name, st.values[i], st.std_error[i],
                       bound ? "  [at a bound]" : "");
    }
  }
  return s;
}

std::string ErrorsLine(const PredictionErrors& e) {
  return fmt::format("one-step RMSE {:.3f} kPa ({} steps), {:.0f} ms open-loop RMSE {:.3f} kPa ({} windows; at the "
                     "horizon end {:.3f} kPa, max |error| {:.2f} kPa)",
                     e.one_step_rmse_kpa, e.one_step_count, e.horizon_s * 1e3, e.open_loop_rmse_kpa, e.windows,
                     e.end_rmse_kpa, e.open_loop_max_abs_kpa);
}

}  // namespace

const char* SysidModelName(SysidModel model) {
  return model == SysidModel::kThinPlate ? "thinplate" : "parametric";
}

SysidModel ParseSysidModel(const std::string& name) {
  if (name == "thinplate") return SysidModel::kThinPlate;
  if (name == "parametric") return SysidModel::kParametric;
  throw std::invalid_argument(fmt::format("unknown model '{}': expected thinplate or parametric", name));
}

std::pair<std::optional<ExcitationKind>, std::string> ParseLogArgument(const std::string& arg) {
  const std::size_t colon = arg.find(':');
  if (colon != std::string::npos && colon > 0) {
    const std::string prefix = arg.substr(0, colon);
    if (prefix == "steps" || prefix == "sweep" || prefix == "random") {
      std::error_code ec;
      if (!std::filesystem::exists(arg, ec)) return {ParseExcitationKind(prefix), arg.substr(colon + 1)};
    }
  }
  return {std::nullopt, arg};
}

namespace {

/// The logs as read, each with the kind its argument names (if any).
struct ReadLogs {
  std::vector<SysidLog> logs;
  std::vector<std::optional<ExcitationKind>> kinds;
};

ReadLogs ReadAllLogs(const SysidOptions& o) {
  if (o.logs.empty()) throw std::invalid_argument("sysid: no log files given");
  if (!(o.horizon_s > 0)) throw std::invalid_argument("sysid: --horizon must be > 0 s");
  ReadLogs r;
  for (const std::string& arg : o.logs) {
    auto [kind, path] = ParseLogArgument(arg);
    r.logs.push_back(ReadLogCsv(path));
    r.kinds.push_back(kind);
  }
  if (o.input_delay_ticks < 0 || o.max_auto_delay < 0) throw std::invalid_argument("sysid: --input-delay must be >= 0");
  return r;
}

/// One fit with the command delayed by some samples.
struct Fitted {
  std::vector<FitLog> logs;
  std::optional<ThinPlateFit> thinplate;
  std::optional<ParametricFit> parametric;
  StepPredictor predictor;
};

Fitted FitWithDelay(const SysidOptions& o, const ReadLogs& in, int delay, bool refine) {
  Fitted f;
  std::vector<SysidLog> delayed;
  for (const SysidLog& L : in.logs) delayed.push_back(DelayCommand(L, delay));
  f.logs = PrepareFitLogs(std::move(delayed), in.kinds, o.holdout);
  // The parametric static stage uses the sweeps whole (see fit_parametric.h): nothing of them is held out.
  if (o.model == SysidModel::kParametric)
    for (FitLog& L : f.logs)
      if (L.kind == ExcitationKind::kSweep) L.train_end = L.size();
  if (o.model == SysidModel::kThinPlate) {
    ThinPlateFitSettings s = o.thinplate;
    s.horizon_s = o.horizon_s;
    s.refine = refine;
    f.thinplate = FitThinPlate(f.logs, s);
    f.predictor = ThinPlatePredictor(f.thinplate->params, f.thinplate->dead_volume);
  } else {
    ParametricFitSettings s = o.parametric;
    s.horizon_s = o.horizon_s;
    s.refine = refine;
    f.parametric = FitParametric(f.logs, s);
    f.predictor = ParametricPredictor(f.parametric->params);
  }
  return f;
}

/// Empty when every least-squares solve of the fit succeeded, else the first failure.
std::string ExplainFitFailure(const Fitted& f) {
  if (f.thinplate) {
    for (const AreaEstimate& a : f.thinplate->areas) {
      const std::string stage = fmt::format("port areas at u = {:.4g} V", a.u);
      if (auto why = ExplainStageFailure(stage, a.converged, a.status, a.rms_kpa, a.initial_rms_kpa, "kPa");
          !why.empty())
        return why;
    }
    for (const FitStage& st : f.thinplate->stages)
      if (auto why = ExplainStageFailure(st); !why.empty()) return why;
  }
  if (f.parametric)
    for (const FitStage& st : f.parametric->stages)
      if (auto why = ExplainStageFailure(st); !why.empty()) return why;
  return {};
}

/// The delay in 0..max_auto_delay whose quick fit predicts its training data
/// best; a delay whose fit fails is skipped (and scored inf).
int ChooseInputDelay(const SysidOptions& o, const ReadLogs& in, SysidOutcome& out) {
  if (!o.auto_input_delay) return o.input_delay_ticks;
  int delay = o.input_delay_ticks;
  double best = HUGE_VAL;
  for (int d = 0; d <= o.max_auto_delay; ++d) {
    const Fitted f = FitWithDelay(o, in, d, false);
    PredictionErrors e;
    if (!ExplainFitFailure(f).empty()) {
      out.delay_scores.emplace_back(d, HUGE_VAL);
      continue;
    }
    for (const FitLog& L : f.logs) {
      if (o.model == SysidModel::kParametric && L.kind != ExcitationKind::kRandom) continue;
      const int H = HorizonSteps(L.log, o.horizon_s);
      e.Merge(EvaluatePredictions(f.predictor, L.log, 0, L.train_end, o.horizon_s, std::max(1, H / 2)));
    }
    out.delay_scores.emplace_back(d, e.open_loop_rmse_kpa);
    if (e.open_loop_rmse_kpa < best) {
      best = e.open_loop_rmse_kpa;
      delay = d;
    }
  }
  return delay;
}

/// The default constants (spec values) as a predictor, for comparison.
StepPredictor DefaultPredictor(const SysidOptions& o, const SysidOutcome& out) {
  if (o.model == SysidModel::kThinPlate) {
    ThinPlateParams d = out.thinplate->params;
    d.valve = ValveParams{};
    d.a_seal = o.thinplate.a_seal;
    return ThinPlatePredictor(d, o.thinplate.dead_volume);
  }
  return ParametricPredictor(ParametricParams{});
}

/// Per-log and headline prediction errors of the fitted and the default model.
void Validate(const SysidOptions& o, const StepPredictor& fitted, const StepPredictor& defaults, SysidOutcome& out) {
  bool any_heldout = false;
  for (const FitLog& f : out.logs) any_heldout = any_heldout || f.has_holdout();
  out.headline_on_training = !any_heldout;
  out.headline.horizon_s = out.headline_default.horizon_s = o.horizon_s;
  for (const FitLog& f : out.logs) {
    LogValidation v;
    v.source = f.log.source;
    v.kind = f.kind;
    v.rows = f.size();
    v.train_rows = f.train_end;
    v.train = EvaluatePredictions(fitted, f.log, 0, f.train_end, o.horizon_s, o.validation_stride);
    if (f.has_holdout()) {
      v.heldout = EvaluatePredictions(fitted, f.log, f.train_end, f.size(), o.horizon_s, o.validation_stride);
      v.heldout_default = EvaluatePredictions(defaults, f.log, f.train_end, f.size(), o.horizon_s, o.validation_stride);
    }
    v.in_headline = o.model == SysidModel::kThinPlate || f.kind == ExcitationKind::kRandom;
    if (v.in_headline) {
      if (any_heldout) {
        out.headline.Merge(v.heldout);
        out.headline_default.Merge(v.heldout_default);
      } else {
        v.train_default = EvaluatePredictions(defaults, f.log, 0, f.train_end, o.horizon_s, o.validation_stride);
        out.headline.Merge(v.train);
        out.headline_default.Merge(v.train_default);
      }
      out.headline_logs += (out.headline_logs.empty() ? "" : ", ") + f.log.source;
    }
    out.validation.push_back(std::move(v));
  }
}

/// The comment lines every params file carries: sources, headline RMSE, delay.
struct CommonComments {
  std::string sources, rmse, delay_note;
};

CommonComments MakeCommonComments(const SysidOptions& o, const SysidOutcome& out) {
  CommonComments c;
  for (const FitLog& f : out.logs)
    c.sources += fmt::format("{}{} ({})", c.sources.empty() ? "" : ", ", f.log.source, ExcitationKindName(f.kind));
  const int delay = out.input_delay_ticks;
  if (delay > 0 || o.auto_input_delay) {
    std::string scores;
    for (const auto& [d, e] : out.delay_scores) scores += fmt::format("{}{}: {:.3f} kPa", scores.empty() ? "" : ", ", d, e);
    c.delay_note = fmt::format(
        "Fitted with the command delayed by {} sample(s) ({:.4g} ms): the plant answers a command that late (valve, "
        "tube, sensor lags); this model has no delay term, so a planner using it should know{}.",
        delay, delay * (out.logs.empty() ? 0.0 : out.logs.front().log.MedianInterval()) * 1e3,
        scores.empty() ? "" : " (auto: training " + std::to_string(static_cast<int>(o.horizon_s * 1e3)) +
                                  " ms open-loop RMSE per delay " + scores + ")");
  }
  c.rmse = fmt::format(
      "{} {:.0f} ms open-loop RMSE {:.3f} kPa, one-step {:.3f} kPa (defaults: {:.3f} / {:.3f} kPa) on {}",
      out.headline_on_training ? "training-data (no holdout)" : "held-out", o.horizon_s * 1e3,
      out.headline.open_loop_rmse_kpa, out.headline.one_step_rmse_kpa, out.headline_default.open_loop_rmse_kpa,
      out.headline_default.one_step_rmse_kpa, out.headline_logs);
  return c;
}

std::string ParametricParamsText(const SysidOutcome& out, const CommonComments& common) {
  const ParametricFit& p = *out.parametric;
  std::vector<double> vols;
  for (const FitLog& f : out.logs) vols.push_back(Mean(f.log.v));
  const double v_cm3 = Mean(vols) * 1e6;
  std::vector<std::string> comments;
  comments.push_back("Parametric pressure model constants (docs/physics.md, parametric section), fitted by");
  comments.push_back(fmt::format("`pneuma sysid --model parametric` from {}.", common.sources));
  comments.push_back(fmt::format("Load: model: {{kind: parametric, params_file: THIS_FILE, volume_cm3: {:.4g}}}", v_cm3));
  comments.push_back(fmt::format("(mean logged volume {:.4g} cm^3; volumes enter the model in cm^3).", v_cm3));
  comments.push_back(common.rmse + ".");
  if (!common.delay_note.empty()) comments.push_back(common.delay_note);
  std::string sig = "1-sigma (nominal, from J^T J at the optimum):";
  const FitStage& u = p.final_uncertainty;
  for (Eigen::Index i = 0; i < u.values.size(); ++i)
    sig += fmt::format(" {} +- {:.3g}", u.names[static_cast<std::size_t>(i)], u.std_error[i]);
  comments.push_back(sig);
  for (const auto& n : p.notes) comments.push_back(n);
  return ParametricParamsYaml(p.params, comments);
}

std::string ThinPlateParamsText(const SysidOutcome& out, const CommonComments& common) {
  const ThinPlateFit& t = *out.thinplate;
  std::vector<double> all_pc, all_pr;
  for (const FitLog& f : out.logs) {
    all_pc.push_back(Mean(f.log.p_c));
    all_pr.push_back(Mean(f.log.p_r));
  }
  const double pc = Mean(all_pc), pr = Mean(all_pr);
  const double vol_cm3 = (t.logged_volume + t.dead_volume) * 1e6;
  std::vector<std::string> comments;
  comments.push_back("Thin-plate valve model (docs/physics.md, thin-plate sections), fitted by `pneuma sysid --model thinplate`");
  comments.push_back(fmt::format("from {}.", common.sources));
  comments.push_back("A problem file (based on chamber-thinplate): plan with it directly, or copy its model: block.");
  comments.push_back(fmt::format("volume_cm3 = logged volume {:.6g} cm^3 + dead volume {:.6g} cm^3 ({}).",
                                 t.logged_volume * 1e6, t.dead_volume * 1e6,
                                 t.dead_volume_fitted ? "fitted" : "held: not identifiable from these logs"));
  comments.push_back(fmt::format("supply: the mean logged p_c and p_r."));
  comments.push_back(common.rmse + ".");
  if (!common.delay_note.empty()) comments.push_back(common.delay_note);
  const FitStage& last = t.stages.back();
  std::string sig = "1-sigma (nominal, from J^T J, " + last.name + "):";
  for (Eigen::Index i = 0; i < last.values.size(); ++i) {
    const std::string& n = last.names[static_cast<std::size_t>(i)];
    if (n.rfind("ln ", 0) == 0)
      sig += fmt::format(" {} +- {:.3g} %", n.substr(3), 100.0 * last.std_error[i]);
    else
      sig += fmt::format(" {} +- {:.3g}", n, last.std_error[i]);
  }
  comments.push_back(sig);
  for (const auto& n : t.notes) comments.push_back(n);
  return ThinPlateProblemYaml(t.params, vol_cm3, pc * 1e-3, pr * 1e-3, comments);
}

void WriteOutputs(const SysidOptions& o, SysidOutcome& out) {
  if (!o.out.empty()) WriteTextFile(o.out, out.params_text, o.force);
  if (!o.report_dir.empty()) {
    // The data and the figures appear in --report together or not at all.
    StagedFolder staged(o.report_dir, SysidReportFileNames(), o.force);
    WriteSysidReportData(out, o, staged.path());
    if (o.run_report_script) RunSysidReportScript(staged.path());
    staged.Commit();
    if (o.run_report_script) out.report_index = (std::filesystem::path(staged.dir()) / "index.html").string();
  }
}

}  // namespace

SysidOutcome RunSysid(const SysidOptions& o) {
  const ReadLogs in = ReadAllLogs(o);
  SysidOutcome out;
  out.model = o.model;
  out.input_delay_ticks = ChooseInputDelay(o, in, out);
  Fitted chosen = FitWithDelay(o, in, out.input_delay_ticks,
                               o.model == SysidModel::kThinPlate ? o.thinplate.refine : o.parametric.refine);
  // A failed fit writes nothing: its constants would be the start's, dressed as a result.
  if (auto why = ExplainFitFailure(chosen); !why.empty())
    throw SysidFitError(fmt::format("sysid: the {} fit failed, nothing written: {}", SysidModelName(o.model), why));
  out.logs = std::move(chosen.logs);
  out.thinplate = std::move(chosen.thinplate);
  out.parametric = std::move(chosen.parametric);
  Validate(o, chosen.predictor, DefaultPredictor(o, out), out);
  const CommonComments common = MakeCommonComments(o, out);
  out.params_text = o.model == SysidModel::kParametric ? ParametricParamsText(out, common) : ThinPlateParamsText(out, common);
  WriteOutputs(o, out);
  return out;
}

std::string FormatSysidSummary(const SysidOutcome& out) {
  std::string s = fmt::format("sysid --model {}: {} log(s)\n", SysidModelName(out.model), out.logs.size());
  for (const FitLog& f : out.logs)
    s += fmt::format("  {}: {} rows, {} ({}), {} training rows, {} held out\n", f.log.source, f.size(),
                     ExcitationKindName(f.kind), f.kind_given ? "given" : "classified", f.train_end,
                     f.size() - f.train_end);
  if (out.input_delay_ticks > 0 || !out.delay_scores.empty()) {
    s += fmt::format("input delay: {} sample(s)", out.input_delay_ticks);
    for (const auto& [d, e] : out.delay_scores) s += fmt::format("{} {}: {:.3f} kPa", d == 0 ? " (auto, training open-loop RMSE per delay:" : ",", d, e);
    s += out.delay_scores.empty() ? "\n" : ")\n";
  }
  if (out.thinplate) {
    const ThinPlateFit& t = *out.thinplate;
    s += fmt::format("port areas per level (stage A, {} levels):\n", t.areas.size());
    s += "    u [V]      a_c [m^2]  (+-%)      a_out [m^2] (+-%)   holds  RMS [kPa]\n";
    for (const AreaEstimate& a : t.areas) {
      const auto pct = [](double ls) { return ls > 10 ? std::string("   n/d") : fmt::format("{:6.2f}", 100.0 * ls); };
      s += fmt::format("  {:+7.3f}   {:10.4e} {}    {:10.4e} {}   {:5d}  {:8.3f}\n", a.u, a.a_c, pct(a.log_std_c),
                       a.a_out, pct(a.log_std_out), a.holds, a.rms_kpa);
    }
    for (const FitStage& st : t.stages) s += StageLines(st, true);
    s += fmt::format("fitted valve: a_max {:.6g} m^2, k {:.6g} 1/V, u0 {:.6g} V (b = {}, a_leak = {:.3g} m^2 held), "
                     "a_seal {:.4g} m^2; effective volume {:.6g} cm^3 (dead volume {:.4g} cm^3, {})\n",
                     t.params.valve.a_max, t.params.valve.k, t.params.valve.u0, t.params.valve.b,
                     t.params.valve.a_leak, t.params.a_seal, (t.logged_volume + t.dead_volume) * 1e6,
                     t.dead_volume * 1e6, t.dead_volume_fitted ? "fitted" : "held");
    for (const auto& n : t.notes) s += "note: " + n + "\n";
  }
  if (out.parametric) {
    const ParametricFit& p = *out.parametric;
    for (const FitStage& st : p.stages) s += StageLines(st, false);
    s += StageLines(p.final_uncertainty, false);
    const ParametricParams& c = p.params;
    s += fmt::format("fitted constants: c2 {:.6g}, c3 {:.6g}, c4 {:.6g}, c5 {:.6g}, c6 {:.6g}, c7 {:.6g}, c8 {:.6g}, "
                     "c9 {:.6g}, cg {:.6g}\n",
                     c.c2, c.c3, c.c4, c.c5, c.c6, c.c7, c.c8, c.c9, c.cg);
    for (const auto& n : p.notes) s += "note: " + n + "\n";
  }
  s += "validation (fitted model):\n";
  for (const LogValidation& v : out.validation) {
    s += fmt::format("  {} training: {}\n", v.source, ErrorsLine(v.train));
    if (v.heldout.one_step_count > 0) {
      s += fmt::format("  {} held out: {}\n", v.source, ErrorsLine(v.heldout));
      s += fmt::format("  {} held out, default constants: {}\n", v.source, ErrorsLine(v.heldout_default));
    }
  }
  s += fmt::format("{} ({}): fitted {}\n", out.headline_on_training ? "training data (no holdout)" : "held-out data",
                   out.headline_logs, ErrorsLine(out.headline));
  s += fmt::format("{} ({}): defaults {}\n", out.headline_on_training ? "training data (no holdout)" : "held-out data",
                   out.headline_logs, ErrorsLine(out.headline_default));
  return s;
}

}  // namespace pneuma::sysid
