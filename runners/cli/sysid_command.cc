// `pneuma sysid LOG.csv... --model thinplate|parametric [--holdout 0.3] --out params.yaml [--report DIR] [--force]`
// Fits the thin-plate port areas / Gompertz shapes or the parametric model to
// identification logs (runners/sysid/sysid_run.h), validates on the held-out
// tails and writes a file a problem can load (runners/sysid/params_output.h).
#include <fmt/core.h>

#include <iostream>
#include <memory>

#include "pneuma/common/cli_numbers.h"
#include "pneuma/runners/cli/commands.h"
#include "pneuma/common/output_guard.h"
#include "pneuma/runners/adapt/adapt_log.h"
#include "pneuma/runners/sysid/params_output.h"
#include "pneuma/runners/sysid/sysid_run.h"

namespace pneuma::cli {
namespace {

// `pneuma sysid --from-adapt-log FILE [--actuator A] --out params.yaml`: the
// constants an adapted run ended with (docs/adaptation.md), as a params file.
void SaveAdaptedParams(const std::string& log, int actuator, const std::string& out, bool force, bool quiet) {
  const AdaptedFromLog a = ReadAdaptedConstants(log, actuator);
  if (const std::string why = a.params.Explain(); !why.empty())
    throw std::invalid_argument(
        fmt::format("{}: actuator {}: the logged constants are not valid: {}", log, actuator, why));
  const std::string text = sysid::ParametricParamsYaml(
      a.params, {fmt::format("online adaptation: actuator {} of {}", actuator, log),
                 fmt::format("the constants of its last accepted or reverted row (t = {} s; {} swaps, {} reverts)",
                             a.t, a.swaps, a.reverts)});
  sysid::WriteTextFile(out, text, force);
  if (!quiet)
    std::cout << fmt::format("sysid: actuator {}: c2 {} c3 {} c4 {} c7 {} c8 {} c9 {} cg {}\n", actuator, a.params.c2,
                             a.params.c3, a.params.c4, a.params.c7, a.params.c8, a.params.c9, a.params.cg);
  std::cout << fmt::format("sysid: wrote {}\n", out);
}

}  // namespace

void AddSysidCommand(CLI::App& app) {
  struct Opts {
    sysid::SysidOptions run;
    std::string model;
    bool quiet = false;
    bool no_refine = false;
    bool no_script = false;
    bool force = false;
    std::string input_delay = "0";
    std::string adapt_log;
    int actuator = 0;
  };
  auto o = std::make_shared<Opts>();
  auto* cmd = app.add_subcommand(
      "sysid", "Fit the thin-plate valve or the parametric model to identification logs (t,u,p,v,v_dot,p_c,p_r CSV)");
  cmd->add_option("logs", o->run.logs,
                  "Log files; prefix steps:, sweep: or random: to name the experiment instead of classifying it "
                  "(required unless --from-adapt-log)");
  cmd->add_option("--from-adapt-log", o->adapt_log,
                  "Instead of fitting: save the constants an adapted `pneuma mpc --adapt` run ended with, from its "
                  "--adapt-log CSV, as a parametric params file (docs/adaptation.md)");
  cmd->add_option("--actuator", o->actuator, "With --from-adapt-log: which actuator's constants (default 0)")
      ->check(CLI::Range(0, 63));
  cmd->add_option("--model", o->model, "thinplate (port areas + Gompertz shapes) or parametric (c2..c9, cg); "
                  "required unless --from-adapt-log")
      ->check(CLI::IsMember({"thinplate", "parametric"}));
  cmd->add_option("--holdout", o->run.holdout, "Held-out tail fraction of every log, for validation")
      ->check(CLI::Range(0.0, 0.9))
      ->capture_default_str();
  cmd->add_option("--out", o->run.out,
                  "Output: parametric -> a params file for model.params_file; thinplate -> a problem file")
      ->required();
  cmd->add_option("--report", o->run.report_dir, "Write report data, PNG figures, index.html and report.md here");
  cmd->add_option("--horizon", o->run.horizon_s, "Open-loop prediction horizon of the fit and the validation [s]")
      ->check(cli::PositiveSeconds())
      ->capture_default_str();
  cmd->add_option("--validation-stride", o->run.validation_stride, "Rows between validation window starts")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--a-leak", o->run.thinplate.a_leak, "thinplate: closed-port area, held [m^2]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--a-seal", o->run.thinplate.a_seal, "thinplate: seal leak area [m^2] (held unless --fit-seal)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_flag("--fit-seal", o->run.thinplate.fit_seal, "thinplate: fit the seal leak area too");
  cmd->add_option("--dead-volume", o->run.thinplate.dead_volume,
                  "thinplate: dead volume added to the logged v [m^3] (fitted only when the piston moves)")
      ->capture_default_str();
  cmd->add_option("--input-delay", o->input_delay,
                  "Command delay of the model in samples (an integer >= 0), or auto: the best of 0..3 by a quick fit")
      ->capture_default_str();
  cmd->add_flag("--no-refine", o->no_refine, "Skip the final joint refinement on the multi-step error");
  cmd->add_flag("--no-figures", o->no_script, "With --report: write the data files only, not the figures");
  cmd->add_flag("--quiet", o->quiet, "Print only the output path");
  cmd->add_flag("--force", o->force, "Replace an existing --out file and --report directory contents");
  cmd->callback([o] {
    // Refused before the (long) fit, not after it.
    CheckWritable(o->run.out, "--out");  // its folder is created; an unwritable path is refused now
    GuardOutputFile(o->run.out, o->force);
    if (!o->adapt_log.empty()) {
      if (!o->run.logs.empty() || (!o->model.empty() && o->model != "parametric"))
        throw std::invalid_argument("--from-adapt-log takes no identification logs and only --model parametric");
      return SaveAdaptedParams(o->adapt_log, o->actuator, o->run.out, o->force, o->quiet);
    }
    if (o->run.logs.empty()) throw std::invalid_argument("sysid: give identification logs (or --from-adapt-log FILE)");
    if (o->model.empty()) throw std::invalid_argument("sysid: --model is required (thinplate or parametric)");
    GuardOutputDir(o->run.report_dir, sysid::SysidReportFileNames(), o->force);
    o->run.force = o->force;
    o->run.model = sysid::ParseSysidModel(o->model);
    if (o->input_delay == "auto") {
      o->run.auto_input_delay = true;
    } else {
      std::size_t used = 0;
      int d = -1;
      try {
        d = std::stoi(o->input_delay, &used);
      } catch (const std::exception&) {
      }
      if (d < 0 || used != o->input_delay.size())
        throw CLI::ValidationError("--input-delay", "expected an integer >= 0 or auto, got '" + o->input_delay + "'");
      o->run.input_delay_ticks = d;
    }
    o->run.thinplate.refine = o->run.parametric.refine = !o->no_refine;
    o->run.run_report_script = !o->no_script;
    const sysid::SysidOutcome out = sysid::RunSysid(o->run);
    if (!o->quiet) std::cout << sysid::FormatSysidSummary(out);
    std::cout << fmt::format("sysid: wrote {}\n", o->run.out);
    if (!out.report_index.empty()) std::cout << fmt::format("sysid: report {}\n", out.report_index);
  });
}

}  // namespace pneuma::cli
