// `pneuma problems` and `pneuma solvers`: what ships, one line each.
#include <fmt/core.h>

#include "pneuma/problems/registry.h"
#include "pneuma/runners/cli/commands.h"
#include "pneuma/solvers/registry.h"

namespace pneuma::cli {

void AddProblemsCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("problems", "List the shipped benchmark problems");
  cmd->callback([] {
    for (const auto& p : ShippedProblems()) fmt::print("{:<18} {}\n", p.name, p.description);
  });
}

void AddSolversCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("solvers", "List the registered solver backends");
  auto names_only = std::make_shared<bool>(false);
  cmd->add_flag("--names", *names_only, "Print the available names only, one per line");
  cmd->callback([names_only] {
    if (*names_only) {
      for (const auto& n : SolverNames()) fmt::print("{}\n", n);
      return;
    }
    for (const auto& s : SolverRegistry()) {
      fmt::print("{:<13} {}{}\n", s.name, s.description, s.available ? "" : " [not built]");
      fmt::print("{:<13} supports: {}\n", "", s.supports);
    }
  });
}

}  // namespace pneuma::cli
