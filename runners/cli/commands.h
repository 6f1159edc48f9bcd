#pragma once
// Each subcommand registers itself on the app; main() only dispatches.
#include <CLI/CLI.hpp>

namespace pneuma::cli {

void AddProblemsCommand(CLI::App& app);
void AddSolversCommand(CLI::App& app);
void AddSolveCommand(CLI::App& app);
void AddCompareCommand(CLI::App& app);
void AddSweepCommand(CLI::App& app);
void AddMergeCommand(CLI::App& app);
void AddReportCommand(CLI::App& app);
void AddRigCommand(CLI::App& app);
void AddExciteCommand(CLI::App& app);
void AddSysidCommand(CLI::App& app);
void AddMpcCommand(CLI::App& app);
void AddRelayCommand(CLI::App& app);
void AddExperimentCommand(CLI::App& app);
void AddBenchCommand(CLI::App& app);

}  // namespace pneuma::cli
