// `pneuma command --to udp://HOST:PORT --mode pressure|torque (--file targets.csv | --generator step|sine|jump|gesture)
//   [--rate HZ] [--duration S] [--n-act N] [--key-file F] [--low X --high X --period S --p-cc PA --seed N]
//   [--horizon S] [--dt S] [--summary FILE]`
// A commander for `pneuma mpc --reference` (docs/reference-channel.md): it
// streams targets and prints what the ACKs said.
#include <fmt/core.h>

#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "pneuma/common/cli_numbers.h"
#include "pneuma/common/output_file.h"
#include "pneuma/common/output_guard.h"
#include "pneuma/common/signals.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/runners/cli/commands.h"
#include "pneuma/runners/loops/commander.h"

namespace pneuma::cli {
namespace {

struct CommandOptions {
  CommanderOptions run;
  GeneratorSpec gen;
  std::string mode = "pressure", file, generator, summary;
  bool n_act_given = false, force = false;
};

void RunCommand(CommandOptions& o) {
  if (o.mode != "pressure" && o.mode != "torque")
    throw std::invalid_argument(fmt::format("--mode: expected pressure or torque, got '{}'", o.mode));
  o.run.torque = o.mode == "torque";
  if (o.file.empty() == o.generator.empty())
    throw std::invalid_argument("give exactly one of --file targets.csv and --generator step|sine|jump|gesture");
  ParseUdpUrl(o.run.to);  // a bad --to fails before anything else
  GuardOutputFile(o.summary, o.force);
  std::unique_ptr<TargetSource> source;
  if (!o.file.empty()) {
    source = LoadTargetCsv(o.file);
    if (!o.n_act_given) o.run.n_act = source->channels();
  } else {
    o.gen.kind = o.generator;
    source = MakeGenerator(o.gen, o.run.n_act, o.run.torque);
  }
  const StopSignals signals;
  o.run.stop = StopSignals::flag();
  const CommanderSummary s = RunCommander(*source, o.run);
  fmt::print(stderr,
             "command: {} REFERENCEs sent, {} acknowledged ({} repeated ACKs), {} unanswered; FAULTs 4: {}, 5: {}, "
             "6: {}; ACK round trip p50/p99/max {:.2f}/{:.2f}/{:.2f} ms; plant time {:.3f} .. {:.3f} s\n",
             s.sent, s.acked, s.repeated_acks, s.unanswered, s.faults[4], s.faults[5], s.faults[6], s.rtt_ms_p50,
             s.rtt_ms_p99, s.rtt_ms_max, s.t_plant_first, s.t_plant_last);
  if (!s.first_fault.empty()) fmt::print(stderr, "command: first FAULT: {}\n", s.first_fault);
  const nlohmann::json j = s.ToJson();
  std::cout << j.dump() << std::endl;
  if (!o.summary.empty()) WriteFileAtomic(o.summary, j.dump(2) + "\n", o.force);
  if (s.acked == 0) {
    fmt::print(stderr, "command: no REFERENCE was acknowledged by {} (is `pneuma mpc --reference` running there?)\n",
               o.run.to);
    throw ExitWith{1};
  }
}

}  // namespace

void AddCommandCommand(CLI::App& app) {
  auto o = std::make_shared<CommandOptions>();
  auto* cmd = app.add_subcommand("command", "Stream targets to `pneuma mpc --reference` (a commander)");
  cmd->add_option("--to", o->run.to, "The controller's reference endpoint, udp://HOST:PORT")->required();
  cmd->add_option("--mode", o->mode, "pressure (Pa per actuator) or torque (N m and p_cc Pa per joint)")
      ->capture_default_str();
  cmd->add_option("--file", o->file, "CSV of t, ch0, ch1, ... (s from the start; Pa, or N m and Pa per joint)");
  cmd->add_option("--generator", o->generator, "step, sine, jump or gesture (instead of --file)");
  auto* n_act = cmd->add_option("--n-act", o->run.n_act, "The controller's actuators (default: the CSV's channels, else 1)")
                    ->check(CLI::Range(1, 64));
  cmd->add_option("--rate", o->run.rate_hz, "REFERENCEs per second [Hz]")->check(cli::PositiveHz())->capture_default_str();
  cmd->add_option("--duration", o->run.duration_s, "Seconds of wall time to stream")
      ->check(cli::NonNegativeSeconds())
      ->capture_default_str();
  cmd->add_option("--horizon", o->run.horizon_s, "Future each REFERENCE carries [s]")
      ->check(cli::NonNegativeSeconds())
      ->capture_default_str();
  cmd->add_option("--dt", o->run.dt, "Spacing of a REFERENCE's points [s]")->capture_default_str();
  cmd->add_option("--low", o->gen.low, "Generator low value (pressure mode Pa, torque mode N m)")->capture_default_str();
  cmd->add_option("--high", o->gen.high, "Generator high value")->capture_default_str();
  cmd->add_option("--period", o->gen.period, "Generator period: step hold, sine cycle, mean gap between jumps [s]")
      ->capture_default_str();
  cmd->add_option("--p-cc", o->gen.p_cc, "Torque mode: co-contraction pressure [Pa]")->capture_default_str();
  cmd->add_option("--seed", o->gen.seed, "Generator seed")->capture_default_str();
  cmd->add_option("--bind", o->run.bind, "The commander's own address")->capture_default_str();
  cmd->add_option("--key-file", o->run.key_file, "The controller's --key-file (authenticated link)");
  cmd->add_option("--summary", o->summary, "Write the ACK statistics as JSON here");
  cmd->add_flag("--force", o->force, "Replace an existing --summary file");
  cmd->callback([o, n_act] {
    o->n_act_given = n_act->count() > 0;
    RunCommand(*o);
  });
}

}  // namespace pneuma::cli
