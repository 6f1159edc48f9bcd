// `pneuma relay --listen udp://127.0.0.1:A --to udp://127.0.0.1:B [--loss P] [--duplicate P]
//   [--reorder P] [--corrupt P] [--foreign P] [--spike-every S --spike-length S --spike-delay S]
//   [--sensor-every S --sensor-length S] [--faults-from S] [--faults-until S] [--blackout S] [--seed N]
//   [--duration S] [--summary FILE]`
// A fault-injecting relay between a driver and the controller, for soak tests
// (hardware/fault_relay.h). Not for production links: it exists to break them.
#include <fmt/core.h>

#include <memory>
#include <stdexcept>
#include <string>

#include "pneuma/common/cli_numbers.h"
#include "pneuma/hardware/relay/fault_relay.h"
#include "pneuma/runners/cli/commands.h"
#include "pneuma/common/output_guard.h"

namespace pneuma::cli {

void AddRelayCommand(CLI::App& app) {
  auto o = std::make_shared<RelayOptions>();
  auto force = std::make_shared<bool>(false);
  auto* cmd = app.add_subcommand(
      "relay", "Fault-injecting UDP relay between a driver and the controller (soak tests)");
  cmd->add_option("--listen", o->listen, "Address the driver sends to (its --controller)")->required();
  cmd->add_option("--to", o->to, "The controller, udp://HOST:PORT")->required();
  cmd->add_option("--bind", o->bind, "Host of the relay's upstream and foreign sockets")->capture_default_str();
  auto prob = CLI::Range(0.0, 1.0);
  cmd->add_option("--loss", o->faults.loss, "Probability a datagram is lost (each direction)")->check(prob);
  cmd->add_option("--duplicate", o->faults.duplicate, "Probability a datagram is sent twice")->check(prob);
  cmd->add_option("--reorder", o->faults.reorder, "Probability a datagram swaps places with its successor")
      ->check(prob);
  cmd->add_option("--corrupt", o->faults.corrupt,
                  "Probability a datagram is corrupted (flipped byte, broken magic or truncation, in turn)")
      ->check(prob);
  cmd->add_option("--foreign", o->faults.foreign, "Probability a STATE is also sent from a foreign address")
      ->check(prob);
  cmd->add_option("--spike-every", o->faults.spike_every_s, "A delay spike per this many seconds (0: none)")
      ->check(cli::NonNegativeSeconds());
  cmd->add_option("--spike-length", o->faults.spike_length_s, "Length of a delay spike [s]")
      ->check(cli::NonNegativeSeconds())
      ->capture_default_str();
  cmd->add_option("--spike-delay", o->faults.spike_delay_s, "Delay of every datagram in a spike [s]")
      ->check(cli::NonNegativeSeconds())
      ->capture_default_str();
  cmd->add_option("--sensor-every", o->faults.sensor_every_s,
                  "A burst of bad sensor data (NaN, inf, <= 0, invalid, bad supply, out of range, bad valid byte; "
                  "in turn) per this many seconds (0: none)")
      ->check(cli::NonNegativeSeconds());
  cmd->add_option("--sensor-length", o->faults.sensor_length_s, "Length of a sensor burst [s]")
      ->check(cli::NonNegativeSeconds())
      ->capture_default_str();
  cmd->add_option("--faults-from", o->faults.from_s, "Faults start this many seconds after the relay")
      ->check(cli::NonNegativeSeconds());
  cmd->add_option("--faults-until", o->faults.until_s, "... and stop at this many (0: never)")
      ->check(cli::NonNegativeSeconds());
  cmd->add_option("--blackout", o->faults.blackout_s,
                  "The last S seconds before --faults-until lose every datagram (the rig vents)")
      ->check(cli::NonNegativeSeconds());
  cmd->add_option("--seed", o->faults.seed, "Seed of every random choice")->capture_default_str();
  cmd->add_option("--duration", o->duration_s, "Stop after this many seconds (0: at SIGINT / SIGTERM)")
      ->check(cli::NonNegativeSeconds());
  cmd->add_option("--rate", o->rate_hz, "Tick rate: a reply later than one tick counts late [Hz]")
      ->check(cli::PositiveHz())
      ->capture_default_str();
  cmd->add_option("--u-min", o->u_min, "The controller's lower command bound [V]")->capture_default_str();
  cmd->add_option("--u-max", o->u_max, "The controller's upper command bound [V]")->capture_default_str();
  cmd->add_option("--u-safe", o->u_safe, "The controller's safe value [V]")->capture_default_str();
  cmd->add_option("--summary", o->summary_path, "Write the counts as JSON to FILE");
  cmd->add_option("--key-file", o->key_file,
                  "The link's key file (both ends'): the relay checks COMMANDs and re-seals rewritten STATEs with it");
  cmd->add_flag("--quiet", o->quiet, "No start line and no summary on stderr");
  cmd->add_flag("--force", *force, "Replace an existing --summary file");
  cmd->callback([o, force] {
    GuardOutputFile(o->summary_path, *force);
    o->force = *force;
    const int code = RunRelay(*o);
    if (code != kRelayExitOk) throw ExitWith{code};  // RunRelay already printed why
  });
}

}  // namespace pneuma::cli
