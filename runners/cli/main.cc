// pneuma: the command-line entry point. Bad input exits non-zero with a
// message naming what was wrong; library code never calls exit().
// Exit codes (docs/cli.md): 0 success, 1 a runtime failure, 2 bad input or a
// usage error (CLI11's own codes are mapped to 2), 3 a rig's HELLO timeout.
#include <fmt/core.h>

#include <algorithm>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "pneuma/runners/cli/commands.h"

#ifndef PNEUMA_VERSION
#define PNEUMA_VERSION "unknown"
#endif
#ifndef PNEUMA_GIT_REVISION
#define PNEUMA_GIT_REVISION "unknown"
#endif

namespace pneuma::cli {

void CheckWritable(const std::string& path, const std::string& option) {
  CreateParentFolder(path);
  const std::filesystem::path p(path);
  const std::string probe = std::filesystem::exists(p) ? path
                            : p.parent_path().empty() ? std::string(".")
                                                      : p.parent_path().string();
  if (std::filesystem::is_directory(path) || ::access(probe.c_str(), W_OK) != 0)
    throw std::invalid_argument(fmt::format("{} {}: cannot be written ({})", option, path,
                                            std::filesystem::is_directory(path) ? "a directory" : std::strerror(errno)));
}

}  // namespace pneuma::cli

namespace {

constexpr int kUsageError = 2;

size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// The closest name within a third of the word's length (at least 2 edits), or "".
std::string Closest(const std::string& word, const std::vector<std::string>& names) {
  std::string best;
  size_t best_d = std::max<size_t>(2, word.size() / 3) + 1;
  for (const auto& n : names) {
    const size_t d = EditDistance(word, n);
    if (d < best_d) best_d = d, best = n;
  }
  return best;
}

std::vector<std::string> CommandNames(const CLI::App& app) {
  std::vector<std::string> names;
  for (const auto* sub : app.get_subcommands([](const CLI::App*) { return true; })) names.push_back(sub->get_name());
  return names;
}

// "unknown option '--solvr' for 'pneuma solve'; did you mean '--solver'?" for the
// first option of the command line its command does not have.
std::string UnknownOptionHint(const CLI::App& app, int argc, char** argv) {
  if (argc < 2) return {};
  const CLI::App* sub = nullptr;
  for (const auto* s : app.get_subcommands([](const CLI::App*) { return true; }))
    if (s->get_name() == argv[1]) sub = s;
  if (!sub) return {};
  std::vector<std::string> names;
  for (const auto* opt : sub->get_options())
    for (const auto& n : opt->get_lnames()) names.push_back("--" + n);
  for (int i = 2; i < argc; ++i) {
    std::string tok = argv[i];
    if (tok.rfind("--", 0) != 0 || tok == "--") continue;
    tok = tok.substr(0, tok.find('='));
    if (std::find(names.begin(), names.end(), tok) != names.end()) continue;
    const std::string guess = Closest(tok, names);
    return fmt::format("unknown option '{}' for 'pneuma {}'{}", tok, sub->get_name(),
                       guess.empty() ? "" : fmt::format("; did you mean '{}'?", guess));
  }
  return {};
}

void AddHelpCommand(CLI::App& app) {
  auto topic = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("help", "Show the commands, or one command's options: pneuma help [COMMAND]");
  cmd->add_option("command", *topic, "A command name");
  cmd->callback([&app, topic] {
    if (topic->empty()) {
      fmt::print("{}", app.get_formatter()->make_help(&app, app.get_name(), CLI::AppFormatMode::Normal));
      return;
    }
    for (const auto* sub : app.get_subcommands([](const CLI::App*) { return true; }))
      if (sub->get_name() == *topic) {
        fmt::print("{}", sub->help());
        return;
      }
    const std::string guess = Closest(*topic, CommandNames(app));
    throw CLI::ValidationError(fmt::format("help: unknown command '{}'{}", *topic,
                                           guess.empty() ? "" : fmt::format("; did you mean '{}'?", guess)));
  });
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Pneuma: trajectory optimization and MPC for pneumatic actuators"};
  app.require_subcommand(1);
  app.set_version_flag("--version", fmt::format("pneuma {} (git {})", PNEUMA_VERSION, PNEUMA_GIT_REVISION));
  app.footer("Run `pneuma help COMMAND` (or `pneuma COMMAND --help`) for a command's options. "
             "Exit codes: 0 success, 1 runtime failure, 2 bad input or usage error.");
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
  pneuma::cli::AddCommandCommand(app);
  pneuma::cli::AddRelayCommand(app);
  pneuma::cli::AddExperimentCommand(app);
  pneuma::cli::AddBenchCommand(app);
  AddHelpCommand(app);
  // An unknown command: say so (with the nearest name) instead of CLI11's "a subcommand is required".
  if (argc >= 2 && argv[1][0] != '-') {
    const auto names = CommandNames(app);
    if (std::find(names.begin(), names.end(), argv[1]) == names.end()) {
      const std::string guess = Closest(argv[1], names);
      fmt::print(stderr, "pneuma: error: unknown command '{}'{}; `pneuma help` lists the commands\n", argv[1],
                 guess.empty() ? "" : fmt::format(" (did you mean '{}'?)", guess));
      return kUsageError;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const pneuma::cli::ExitWith& e) {
    return e.code;
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    const std::string hint = UnknownOptionHint(app, argc, argv);
    fmt::print(stderr, "pneuma: error: {}\n", hint.empty() ? e.what() : hint);
    if (argc >= 2) fmt::print(stderr, "Run `pneuma help {}` for its options.\n", argv[1]);
    return kUsageError;
  } catch (const std::exception& e) {
    fmt::print(stderr, "pneuma: error: {}\n", e.what());
    return kUsageError;
  }
  return 0;
}
