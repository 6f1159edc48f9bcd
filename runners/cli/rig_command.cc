// `pneuma rig --controller udp://127.0.0.1:PORT [--n-act 40] [--rate 200] [--lockstep]
//   [--config rig.yaml] [--mode hand|chamber] [--duration S] [--ticks N] [--log DIR]
//   [--seed N] [--bind udp://127.0.0.1:0] [--summary FILE] [--force]`
// The simulated rig as the driver end of the wire protocol (hardware/rig_process.h).
// Precedence: built-in defaults < --config file < the flags given here.
#include <fmt/core.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "pneuma/common/cli_numbers.h"
#include "pneuma/hardware/sim/rig_config.h"
#include "pneuma/hardware/rig/rig_process.h"
#include "pneuma/runners/cli/commands.h"
#include "pneuma/common/output_guard.h"
#include "pneuma/hardware/protocol/udp.h"

namespace pneuma::cli {
namespace {

struct RigCliOptions {
  std::string controller;
  std::string bind = "udp://127.0.0.1:0";
  std::string config_path;
  std::string key_file;
  int n_act = 40;
  double rate_hz = 200.0;
  std::string mode = "hand";
  std::uint64_t seed = 1;
  bool lockstep = false;
  double duration_s = 0.0;
  std::int64_t ticks = 0;
  std::string log_dir;
  std::string summary_path;
  double hello_timeout_s = 10.0;
  double tick_timeout_s = 1.0;
  bool quiet = false;
  bool force = false;  // replace existing --log / --summary files
  // Which flags were given (they override the config file).
  CLI::Option* n_act_opt = nullptr;
  CLI::Option* rate_opt = nullptr;
  CLI::Option* mode_opt = nullptr;
  CLI::Option* seed_opt = nullptr;
};

void RunRigCommand(const RigCliOptions& o) {
  RigOptions r;
  r.controller = o.controller;
  r.bind = o.bind;
  if (!o.config_path.empty()) r.config = LoadRigConfig(o.config_path);  // throws naming file and key
  if (o.n_act_opt->count() > 0) r.config.n_act = o.n_act;
  if (o.rate_opt->count() > 0) r.config.rate_hz = o.rate_hz;
  if (o.mode_opt->count() > 0) r.config.mode = ParseRigMode(o.mode);
  if (o.seed_opt->count() > 0) r.config.seed = o.seed;
  if (auto why = r.config.Explain(); !why.empty())
    throw std::invalid_argument(fmt::format("rig: {}{}", why,
                                            o.config_path.empty() ? "" : " (after applying " + o.config_path + ")"));
  if (!o.log_dir.empty()) {  // the files RigLog writes: DIR/actuator_XX.csv
    std::vector<std::string> logs;
    for (int i = 0; i < r.config.n_act; ++i) logs.push_back(fmt::format("actuator_{:02d}.csv", i));
    GuardOutputDir(o.log_dir, logs, o.force);
  }
  GuardOutputFile(o.summary_path, o.force);
  r.lockstep = o.lockstep;
  r.duration_s = o.duration_s;
  r.ticks = o.ticks;
  r.log_dir = o.log_dir;
  r.summary_path = o.summary_path;
  r.force = o.force;
  r.hello_timeout_s = o.hello_timeout_s;
  r.tick_timeout_s = o.tick_timeout_s;
  r.quiet = o.quiet;
  r.key_file = o.key_file;
  try {
    if (const std::string w = UnauthenticatedBindWarning("pneuma rig", ParseUdpUrl(o.bind), !o.key_file.empty());
        !w.empty())
      fmt::print(stderr, "{}\n", w);
  } catch (const std::invalid_argument&) {
    // a bad --bind: RunRig refuses it with its own message
  }
  const int code = RunRig(r);
  if (code != kRigExitOk) throw ExitWith{code};  // RunRig already printed why
}

}  // namespace

void AddRigCommand(CLI::App& app) {
  auto o = std::make_shared<RigCliOptions>();
  auto* cmd = app.add_subcommand(
      "rig", "Run the simulated hand (or chambers) as the hardware driver, speaking the wire protocol over UDP");
  cmd->add_option("--controller", o->controller, "Controller address udp://HOST:PORT")->required();
  cmd->add_option("--bind", o->bind, "The rig's own address (port 0: ephemeral)")->capture_default_str();
  cmd->add_option("--key-file", o->key_file,
                  "Authenticate the link: a file (mode 600) of 32+ secret bytes or 64+ hex digits, the controller's");
  cmd->add_option("--config", o->config_path, "Rig YAML file (keys: see hardware/rig_config.cc)")
      ->check(CLI::ExistingFile);
  o->n_act_opt = cmd->add_option("--n-act", o->n_act, "Actuators, 1..64 (hand mode: even)")
                     ->check(CLI::Range(1, 64))
                     ->capture_default_str();
  o->rate_opt = cmd->add_option("--rate", o->rate_hz, "Tick rate [Hz]")
                    ->check(cli::HzIn(1e-3, 1e5))
                    ->capture_default_str();
  o->mode_opt = cmd->add_option("--mode", o->mode, "hand (muscles on joints) or chamber (volume-locked chambers)")
                    ->check(CLI::IsMember({"hand", "chamber"}))
                    ->capture_default_str();
  o->seed_opt = cmd->add_option("--seed", o->seed, "Seed of every noise source")->capture_default_str();
  cmd->add_flag("--lockstep", o->lockstep, "Wait for each COMMAND (plant clock) instead of running in real time");
  cmd->add_option("--duration", o->duration_s, "Stop after this much plant time [s] (0: no limit)")
      ->check(cli::NonNegativeSeconds());
  cmd->add_option("--ticks", o->ticks, "Stop after this many ticks (0: no limit)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--log", o->log_dir, "Write DIR/actuator_XX.csv (t,u,p,v,v_dot,p_c,p_r) every tick");
  cmd->add_option("--summary", o->summary_path, "Write the run summary as JSON to FILE");
  cmd->add_option("--hello-timeout", o->hello_timeout_s, "Give up waiting for the HELLO reply after [s]")
      ->check(cli::PositiveSeconds())
      ->capture_default_str();
  cmd->add_option("--tick-timeout", o->tick_timeout_s, "Lockstep: a tick without COMMAND ends after [s]")
      ->check(cli::PositiveSeconds())
      ->capture_default_str();
  cmd->add_flag("--quiet", o->quiet, "No start line and no summary on stderr");
  cmd->add_flag("--force", o->force, "Replace existing --log and --summary files");
  cmd->callback([o] { RunRigCommand(*o); });
}

}  // namespace pneuma::cli
