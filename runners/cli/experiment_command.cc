// `pneuma experiment mpc-vs-pidf|robustness|hand|commanded|adapt [--out DIR] [--duration S] [--solver NAME] [--force]`
#include <fmt/core.h>
#include <unistd.h>

#include <climits>
#include <filesystem>

#include "pneuma/common/cli_numbers.h"
#include "pneuma/runners/cli/commands.h"
#include "pneuma/common/output_guard.h"
#include "pneuma/runners/loops/experiments.h"

namespace pneuma::cli {

void AddExperimentCommand(CLI::App& app) {
  auto o = std::make_shared<ExperimentOptions>();
  auto* cmd = app.add_subcommand("experiment", "Run a real-time experiment: mpc-vs-pidf, robustness, hand, commanded or adapt");
  cmd->add_option("name", o->name, "mpc-vs-pidf | robustness | hand | commanded | adapt")->required();
  cmd->add_option("--out", o->out_dir, "Directory for NAME.jsonl (default out/experiments)");
  cmd->add_option("--duration", o->duration_s, "Seconds of plant time (default: 6, 6, 60, 10, 120 per run)")
      ->check(cli::NonNegativeSeconds());
  cmd->add_option("--solver", o->solver, "MPC solver backend (default boxddp)");
  auto force = std::make_shared<bool>(false);
  cmd->add_flag("--force", *force, "Replace an existing DIR/NAME.jsonl (an experiment's file holds its last run)");
  cmd->callback([o, force] {
    GuardOutputDir(o->out_dir, {o->name + ".jsonl"}, *force);  // the folder is created if missing
    char self[PATH_MAX];
    const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
    if (n > 0) o->pneuma_binary.assign(self, static_cast<size_t>(n));
    fmt::print("results: {}\n", RunExperiment(*o));
  });
}

}  // namespace pneuma::cli
