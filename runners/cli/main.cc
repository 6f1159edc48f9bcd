// pneuma: the command-line entry point. Bad input exits non-zero with a
// message naming what was wrong; library code never calls exit().
#include <fmt/core.h>

#include <exception>

#include "pneuma/runners/cli/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"Pneuma: trajectory optimization and MPC for pneumatic actuators"};
  app.require_subcommand(1);
  pneuma::cli::AddProblemsCommand(app);
  pneuma::cli::AddSolversCommand(app);
  pneuma::cli::AddSolveCommand(app);
  pneuma::cli::AddCompareCommand(app);
  pneuma::cli::AddSweepCommand(app);
  pneuma::cli::AddMergeCommand(app);
  pneuma::cli::AddReportCommand(app);
  pneuma::cli::AddRigCommand(app);
  pneuma::cli::AddExciteCommand(app);
  pneuma::cli::AddSysidCommand(app);
  pneuma::cli::AddMpcCommand(app);
  pneuma::cli::AddRelayCommand(app);
  pneuma::cli::AddExperimentCommand(app);
  pneuma::cli::AddBenchCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    fmt::print(stderr, "pneuma: error: {}\n", e.what());
    return 2;
  }
  return 0;
}
