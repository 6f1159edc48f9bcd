// `pneuma excite --listen udp://127.0.0.1:PORT --plan steps|sweep|random --out log.csv [--force] [plan options]`
// Plays the controller's side of the wire protocol to run an identification
// experiment through any driver (runners/sysid/excite.h); writes the log(s)
// that `pneuma sysid` reads (runners/sysid/log_csv.h).
#include <fmt/core.h>

#include <iostream>
#include <memory>

#include "pneuma/common/cli_numbers.h"
#include "pneuma/runners/cli/commands.h"
#include "pneuma/common/output_guard.h"
#include "pneuma/runners/loops/excite.h"
#include "pneuma/hardware/protocol/udp.h"

namespace pneuma::cli {

void AddExciteCommand(CLI::App& app) {
  struct Opts {
    sysid::ExciteOptions run;
    std::string plan = "steps";
    bool no_shuffle = false;
    bool force = false;
  };
  auto o = std::make_shared<Opts>();
  sysid::ExciteOptions& r = o->run;
  auto* cmd = app.add_subcommand(
      "excite", "Run an identification experiment through a driver (as the controller end of the wire protocol)");
  cmd->add_option("--listen", r.listen, "Controller address udp://HOST:PORT to bind (port 0: ephemeral)")
      ->capture_default_str();
  cmd->add_option("--plan", o->plan,
                  "steps: holds from each extreme; sweep: slow up-down sweep; random: low-passed random commands")
      ->required()
      ->check(CLI::IsMember({"steps", "sweep", "random"}));
  cmd->add_option("--out", r.out, "Log CSV (t,u,p,v,v_dot,p_c,p_r); with --n-act > 1, OUT_XX.csv per actuator")
      ->required();
  cmd->add_option("--n-act", r.n_act, "Actuators (must equal the driver's)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--seed", r.plan.seed, "Seed of the level order (steps) and the random plan; actuator i adds i")
      ->capture_default_str();
  cmd->add_option("--u-min", r.plan.u_min, "Low end of the command range: full vent [V]")->capture_default_str();
  cmd->add_option("--u-max", r.plan.u_max, "High end of the command range: full fill [V]")->capture_default_str();
  cmd->add_option("--levels", r.plan.steps.levels, "steps: command levels [V]");
  cmd->add_option("--hold", r.plan.steps.hold_s, "steps: hold per level [s]")
      ->check(cli::PositiveSeconds())
      ->capture_default_str();
  cmd->add_option("--reset", r.plan.steps.reset_s, "steps: full vent / fill before each level [s]")
      ->check(cli::NonNegativeSeconds())
      ->capture_default_str();
  cmd->add_flag("--no-shuffle", o->no_shuffle, "steps: keep the level order as given");
  cmd->add_option("--sweep-rate-center", r.plan.sweep.rate_center, "sweep: speed near u = 0 [V/s]")
      ->capture_default_str();
  cmd->add_option("--sweep-rate-edge", r.plan.sweep.rate_edge, "sweep: speed at the range ends [V/s]")
      ->capture_default_str();
  cmd->add_option("--sweep-center", r.plan.sweep.center_halfwidth, "sweep: |u| below which the speed is the centre's [V]")
      ->capture_default_str();
  cmd->add_option("--duration", r.plan.random.duration_s, "random: length [s]")
      ->check(cli::PositiveSeconds())
      ->capture_default_str();
  cmd->add_option("--cutoff", r.plan.random.cutoff_hz, "random: low-pass corner [Hz]")
      ->check(cli::PositiveHz())
      ->capture_default_str();
  cmd->add_option("--amplitude", r.plan.random.amplitude, "random: level range +-A [V]")->capture_default_str();
  cmd->add_option("--wide-amplitude", r.plan.random.wide_amplitude, "random: wide level range [V]")
      ->capture_default_str();
  cmd->add_option("--wide-fraction", r.plan.random.wide_fraction, "random: share of wide levels [0, 1]")
      ->capture_default_str();
  cmd->add_option("--rate", r.rate_hz, "Rate announced in HELLO replies [Hz] (the plan follows the driver's rate)")
      ->check(cli::PositiveHz())
      ->capture_default_str();
  cmd->add_option("--hello-timeout", r.hello_timeout_s, "Give up waiting for the driver's HELLO after [s]")
      ->check(cli::PositiveSeconds())
      ->capture_default_str();
  cmd->add_option("--idle-timeout", r.idle_timeout_s, "End with an error when the driver is silent for [s]")
      ->check(cli::PositiveSeconds())
      ->capture_default_str();
  cmd->add_option("--vent-ticks", r.vent_ticks, "Ticks of the vent command (-1 V) after the plan")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--key-file", r.key_file,
                  "Authenticate the link: a file (mode 600) of 32+ secret bytes or 64+ hex digits, the driver's too");
  cmd->add_flag("--quiet", r.quiet, "No progress lines on stderr");
  cmd->add_flag("--force", o->force, "Replace existing log files");
  cmd->callback([o] {
    // Before binding the socket: a refusal must not leave a driver waiting.
    GuardOutputFiles(sysid::ExciteOutputPaths(o->run.out, o->run.n_act), o->force);
    o->run.force = o->force;
    o->run.plan.kind = sysid::ParseExcitationKind(o->plan);
    o->run.plan.steps.shuffle = !o->no_shuffle;
    sysid::ExciteController controller(o->run);
    if (const std::string w = UnauthenticatedBindWarning("excite", controller.local_address(), !o->run.key_file.empty());
        !w.empty())
      std::cerr << w << "\n";
    const sysid::ExciteSummary s = controller.Run();
    for (const auto& f : s.files) std::cout << fmt::format("excite: wrote {} ({} rows)\n", f, s.rows);
  });
}

}  // namespace pneuma::cli
