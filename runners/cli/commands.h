#pragma once
// Each subcommand registers itself on the app; main() only dispatches.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <string>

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
void AddCommandCommand(CLI::App& app);
void AddRelayCommand(CLI::App& app);
void AddExperimentCommand(CLI::App& app);
void AddBenchCommand(CLI::App& app);

/// Thrown by a command whose run finished but failed (e.g. `solve` ending
/// infeasible): main() exits with `code`; the command already said why.
struct ExitWith {
  int code;
};

/// Refused before any work when `path` (a file to write or append to) cannot
/// be written; its folder is created as needed.
void CheckWritable(const std::string& path, const std::string& option);

/// Output folders are created as needed: the folder `path` is written into.
inline void CreateParentFolder(const std::string& path) {
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (!dir.empty()) std::filesystem::create_directories(dir);
}

}  // namespace pneuma::cli
